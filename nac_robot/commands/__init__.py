"""Sub-commands of the ``nac-robot`` CLI (see :mod:`nac_robot.cli` for the module contract)."""
