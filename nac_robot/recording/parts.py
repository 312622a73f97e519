"""A recording kept as numbered part files, for runs that may be killed; merging and verifying.

How rerun-sdk 0.41.0 behaves here (``tests/test_recording.py`` checks it):

* A writer killed with SIGKILL leaves a file with no RRD footer: ``rerun rrd verify`` fails on the
  missing footer, ``rerun rrd verify --check-footers false`` passes, ``rerun rrd stats`` and the
  catalog server read it; a chunk cut off mid-write is dropped, the ones before it are kept.
* rerun cannot append to an ``.rrd``: ``save`` truncates, and the catalog server rejects
  concatenated files ("More than one RRD manifest"). A resumed run therefore writes one part file
  per chunk of work into a folder (:class:`RecordingParts`), all under one recording id, and
  :func:`merge_recordings` assembles them into one file, atomically. The viewer also opens the
  parts directly (``rerun parts/*.rrd``) as one recording.
* Every ``send_columns`` call is a chunk of its own (the SDK's batcher does not merge them), so a
  file written rollout by rollout holds hundreds of times more chunks than it needs (larger,
  slower to load). ``rerun rrd optimize`` compacts them to the lower bound ``rerun rrd stats``
  reports (:func:`chunk_stats`), keeping the recording id and the blueprint.
* Each part stores where it ended on ``sim_time`` (``part_NNNNN.json``), so the next part, from a
  resumed process too, continues the clock there.
"""

from __future__ import annotations

import json
import os
import re
import uuid
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import mujoco

from nac_robot.errors import InvalidInputError, NacRobotError
from nac_robot.recording.common import run_rerun_cli
from nac_robot.recording.writer import EpisodeRecorder
from nac_robot.storage.atomic import atomic_write_text


class PartRecorder(EpisodeRecorder):
    """An :class:`EpisodeRecorder` of one part: on close it also writes where its clock ended."""

    def __init__(self, clock_file: Path, *args: object, **kwargs: object) -> None:
        self.clock_file = clock_file
        super().__init__(*args, **kwargs)  # type: ignore[arg-type]

    def close(self) -> None:
        """Close the part, then store its end on ``sim_time`` (atomically)."""
        if self._closed:
            return
        super().close()
        atomic_write_text(self.clock_file, json.dumps({"sim_time_end_s": self.clock_s}) + "\n")


class RecordingParts:
    """One recording kept as numbered part files in a folder, for runs that may be killed.

    Each part (e.g. one learning update's episodes) is its own ``.rrd``, all under one recording
    id (kept in ``recording_id.txt`` so a resumed process reuses it). Re-opening part ``i``
    truncates it, so an update cut off by a kill and re-run on resume is logged exactly once;
    :meth:`discard_from` drops parts past the resume point. ``directory`` is created.
    """

    PATTERN = "part_{index:05d}.rrd"

    def __init__(self, directory: str | Path, *, application_id: str = "nac_robot") -> None:
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=True)
        self.application_id = application_id
        id_file = self.directory / "recording_id.txt"
        if id_file.exists():
            self.recording_id = id_file.read_text().strip()
            if not re.fullmatch(r"[0-9a-f]{32}", self.recording_id):
                raise InvalidInputError(
                    f"{id_file} holds {self.recording_id!r}, not a 32-hex-digit recording id; "
                    "delete the folder to start a new recording"
                )
        else:
            self.recording_id = uuid.uuid4().hex
            atomic_write_text(id_file, self.recording_id + "\n")

    def part_path(self, index: int) -> Path:
        """Path of part ``index`` (>= 0)."""
        if index < 0:
            raise InvalidInputError(f"part index must be >= 0, got {index}")
        return self.directory / self.PATTERN.format(index=index)

    def open(self, index: int, model: mujoco.MjModel, **recorder_kwargs: object) -> PartRecorder:
        """An :class:`EpisodeRecorder` writing part ``index`` (truncated if it exists).

        The static geometry and the blueprint go into a part only when no part with a lower index
        exists (normally part 0), so the merged recording holds them once; open the parts together
        (or merged), not one later part alone. The part's first rollout starts on ``sim_time``
        where the part before it ended.
        """
        reserved = {"recording_id", "application_id", "write_static", "sim_time_start_s"}
        reserved &= set(recorder_kwargs)
        if reserved:
            raise InvalidInputError(f"RecordingParts sets {sorted(reserved)} itself")
        path = self.part_path(index)
        path.unlink(missing_ok=True)  # a part cut off by a kill is rewritten from scratch
        self._clock_file(index).unlink(missing_ok=True)
        earlier = [i for i in self.indices() if i < index]
        return PartRecorder(
            self._clock_file(index),
            path,
            model,
            application_id=self.application_id,
            recording_id=self.recording_id,
            write_static=not earlier,
            sim_time_start_s=self._end_of(earlier),
            **recorder_kwargs,
        )

    def _clock_file(self, index: int) -> Path:
        return self.part_path(index).with_suffix(".json")

    def _end_of(self, earlier: Sequence[int]) -> float:
        """Where the latest of the ``earlier`` parts that stored its end ended on ``sim_time``."""
        for i in sorted(earlier, reverse=True):
            try:
                return float(json.loads(self._clock_file(i).read_text())["sim_time_end_s"])
            except (OSError, ValueError, KeyError, TypeError):
                continue  # a part from a killed process: its end was not stored
        return 0.0

    def indices(self) -> list[int]:
        """Indices of the part files present, ascending."""
        found = (re.fullmatch(r"part_(\d+)\.rrd", p.name) for p in self.directory.glob("part_*"))
        return sorted(int(m[1]) for m in found if m)

    def paths(self) -> list[Path]:
        """The part files present, in index order."""
        return [self.part_path(i) for i in self.indices()]

    def discard_from(self, index: int) -> None:
        """Delete every part with index >= ``index`` (resume from before that part)."""
        for i in self.indices():
            if i >= index:
                self.part_path(i).unlink()
                self._clock_file(i).unlink(missing_ok=True)

    def merge(self, out_path: str | Path) -> Path:
        """Merge all parts into ``out_path`` (atomically replaced). See :func:`merge_recordings`."""
        return merge_recordings(self.paths(), out_path)


def merge_recordings(paths: Sequence[str | Path], out_path: str | Path) -> Path:
    """Merge ``.rrd`` files (or compact one) with ``rerun rrd optimize`` into a temporary file in
    the same folder, renamed over ``out_path``, so readers never see a half-written file.

    Files without a footer (from a killed writer) are read as far as they are intact
    (``--continue-on-error``); the output has a footer.
    """
    sources = [Path(p) for p in paths]
    if not sources:
        raise InvalidInputError("merge_recordings needs at least one .rrd file")
    for p in sources:
        if not p.is_file():
            raise InvalidInputError(f"recording {p} does not exist")
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.{uuid.uuid4().hex[:8]}.tmp")  # same folder: atomic rename
    try:
        proc = run_rerun_cli(
            ["rrd", "optimize", "--continue-on-error", *map(str, sources), "-o", str(tmp)]
        )
        if proc.returncode != 0 or not tmp.is_file():
            names = [str(p) for p in sources]
            raise InvalidInputError(f"rerun rrd optimize failed on {names}: {proc.stderr[-500:]}")
        os.replace(tmp, out)
    finally:
        tmp.unlink(missing_ok=True)
    return out


def verify_recording(path: str | Path, *, require_footer: bool = True) -> None:
    """Run ``rerun rrd verify`` on a file; raise :class:`InvalidInputError` with its message if the
    file cannot be loaded. ``require_footer=False`` accepts a killed writer's footer-less file."""
    p = Path(path)
    if not p.is_file():
        raise InvalidInputError(f"recording {p} does not exist")
    args = ["rrd", "verify", str(p)]
    if not require_footer:
        args[2:2] = ["--check-footers", "false"]
    proc = run_rerun_cli(args)
    if proc.returncode != 0:
        raise InvalidInputError(f"recording {p} does not verify: {proc.stderr.strip()[-500:]}")


class ChunkStats(NamedTuple):
    """How a file is chunked, as ``rerun rrd stats`` reports it (2 MiB chunk target)."""

    lower_bound: int  # the fewest chunks its temporal data could be stored in
    effective: int  # the chunks it has for that data
    ratio: float  # effective / lower_bound, as rerun prints it

    @property
    def excess_factor(self) -> float:
        """``effective / lower_bound`` (1.0: as compact as it can be)."""
        return self.effective / max(self.lower_bound, 1)


_NUMBER = r"([0-9][0-9\s\u2009\u202f,]*)"  # rerun groups digits with thin spaces


def _integer(text: str) -> int:
    return int(re.sub(r"\D", "", text))


def parse_chunk_stats(text: str) -> ChunkStats:
    """The chunk figures in the output of ``rerun rrd stats`` (its "theoretical lower bound" and
    "effective" lines; a :class:`NacRobotError` without them)."""
    lower = re.search(r"theoretical lower bound:\s*" + _NUMBER + r"\s*chunks", text)
    eff = re.search(r"effective:\s*" + _NUMBER + r"\s*chunks\s*\(([0-9.]+)\s*\u00d7\)", text)
    if lower is None or eff is None:
        raise NacRobotError(f"rerun rrd stats printed no chunk figures: {text[-300:]!r}")
    return ChunkStats(_integer(lower[1]), _integer(eff[1]), float(eff[2]))


def chunk_stats(path: str | Path) -> ChunkStats:
    """``rerun rrd stats`` of one file: its chunks against the lower bound (an
    :class:`InvalidInputError` where there is no such file or rerun cannot read it)."""
    p = Path(path)
    if not p.is_file():
        raise InvalidInputError(f"recording {p} does not exist")
    proc = run_rerun_cli(["rrd", "stats", "--continue-on-error", str(p)])
    if proc.returncode != 0:
        raise InvalidInputError(f"rerun rrd stats failed on {p}: {proc.stderr.strip()[-300:]}")
    return parse_chunk_stats(proc.stdout + proc.stderr)
