"""Looking at a recording: the native viewer where there is a display, else rerun's web viewer.

Every server binds 127.0.0.1 only; from another computer an SSH tunnel forwards its ports. Where
the native viewer cannot start (no display, a ``DISPLAY`` naming no X server, a viewer that exits
with an error), :func:`open_viewer` prints how to serve the file to a browser instead.
"""

from __future__ import annotations

import os
import re
import shlex
import socket
import subprocess
import sys
import tempfile
from pathlib import Path

from nac_robot.errors import InvalidInputError
from nac_robot.recording.common import LOOPBACK, rerun_executable
from nac_robot.recording.server import (
    DEFAULT_GRPC_PORT,
    DEFAULT_WEB_PORT,
    WebViewerServer,
    free_port,
    serve_web_command,
    viewer_url,
)


def _unix_socket_answers(address: str) -> bool:
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
        s.settimeout(1.0)
        try:
            s.connect(address)
        except OSError:
            return False
    return True


def _x_server_reachable(display: str) -> bool:
    """Whether an X server answers at ``display`` (``[host]:N[.S]``): its Unix socket (also in
    Linux's abstract namespace) for a local display, TCP port 6000 + N for a remote one."""
    m = re.fullmatch(r"(?P<host>[^:]*):(?P<n>\d+)(\.\d+)?", display.strip())
    if m is None:
        return False
    host, n = m["host"], int(m["n"])
    if host in ("", "unix") or host.endswith("/unix"):
        path = f"/tmp/.X11-unix/X{n}"
        return any(_unix_socket_answers(address) for address in (path, "\0" + path))
    try:
        with socket.create_connection((host, 6000 + n), timeout=1.0):
            return True
    except OSError:
        return False


def _wayland_reachable(name: str) -> bool:
    runtime = Path(os.environ.get("XDG_RUNTIME_DIR", ""))
    return _unix_socket_answers(str(Path(name) if name.startswith("/") else runtime / name))


def display_problem() -> str | None:
    """Why no native window can be opened here (one line), or None if one can (macOS, Windows,
    or a Wayland or X server that answers on Linux)."""
    if sys.platform in ("darwin", "win32"):
        return None
    wayland, x11 = os.environ.get("WAYLAND_DISPLAY"), os.environ.get("DISPLAY")
    if (wayland and _wayland_reachable(wayland)) or (x11 and _x_server_reachable(x11)):
        return None
    if x11:
        return f"no X server answers at DISPLAY={x11}"
    if wayland:
        return f"no Wayland compositor answers at WAYLAND_DISPLAY={wayland}"
    return "no display here (neither DISPLAY nor WAYLAND_DISPLAY is set)"


def display_available() -> bool:
    """Whether a native window can be opened (see :func:`display_problem`)."""
    return display_problem() is None


def serve_instructions(
    path: str | Path,
    *,
    web_port: int = DEFAULT_WEB_PORT,
    grpc_port: int = DEFAULT_GRPC_PORT,
    why: str = "No display here",
) -> str:
    """How to look at a recording in a browser, from a machine without a display: rerun's web
    viewer served on this machine's loopback only, both ports forwarded by an SSH tunnel."""
    p = Path(path)
    args = serve_web_command(p, web_port=web_port, grpc_port=grpc_port)
    script = Path(sys.executable).parent / "rerun"  # the venv's console script, as a user types it
    cmd = shlex.join([str(script) if script.exists() else args[0], *args[1:]])
    return (
        f"{why}: serve {p} to a browser with rerun's web viewer.\n"
        f"  1. On this machine:  {cmd}\n"
        f"     (or: nac-robot replay ... --serve [--web-port P] [--grpc-port Q]; 0: a free one)\n"
        f"  2. On your computer: ssh -N -L {web_port}:localhost:{web_port} "
        f"-L {grpc_port}:localhost:{grpc_port} USER@THIS_HOST\n"
        f"  3. Open {viewer_url(web_port, grpc_port)}\n"
        f"  Or copy the file to a computer with a display and run: rerun {p.name}"
    )


def serve_web(
    path: str | Path, *, web_port: int | None = None, grpc_port: int | None = None
) -> int:
    """Serve a recording with rerun's web viewer on 127.0.0.1 until interrupted (Ctrl-C); returns
    the exit code (0 after Ctrl-C, else the server's). The ports are chosen as
    :func:`~nac_robot.recording.server.resolve_port` says (defaults 9090 and 9876)."""
    p = Path(path)
    if not p.is_file():
        raise InvalidInputError(f"recording {p} does not exist")
    server = WebViewerServer(p, web_port=web_port, grpc_port=grpc_port)
    with server:
        w, g = server.web_port, server.grpc_port
        try:  # a Ctrl-C as soon as the address is printed stops it as cleanly as a later one
            print(
                f"Serving {p} on 127.0.0.1 (Ctrl-C stops). Open {server.url}\n"
                f"From another computer: ssh -N -L {w}:localhost:{w} -L {g}:localhost:{g} "
                "USER@THIS_HOST, then open the same address.",
                flush=True,
            )
            code = server.wait()
        except KeyboardInterrupt:
            return 0
    return 0 if code in (0, -2, 130) else int(code)


def open_viewer(path: str | Path) -> int:
    """Open a recording in the native rerun viewer; where it cannot start, print how to serve it
    to a browser (:func:`serve_instructions`) instead. Returns 0 either way."""
    p = Path(path)
    if not p.is_file():
        raise InvalidInputError(f"recording {p} does not exist; run `make learn-swing` first")
    problem = display_problem()
    if problem is not None:
        print(serve_instructions(p, why=problem[0].upper() + problem[1:]))
        return 0
    print(f"Opening {p} in the rerun viewer", flush=True)
    # The native viewer also starts a gRPC server: keep it on loopback, on a free port.
    cmd = [str(rerun_executable()), "--bind", LOOPBACK, "--port", str(free_port()), str(p)]
    with tempfile.TemporaryFile(prefix="nac_robot_viewer_") as log:
        code = subprocess.call(cmd, stdin=subprocess.DEVNULL, stderr=log)
        if code == 0:
            return 0
        log.seek(0)
        lines = [ln for ln in log.read().decode(errors="replace").splitlines() if ln.strip()]
    errors = [ln for ln in lines if ln.startswith("Error")] or lines or ["no output"]
    why = f"The native viewer could not start ({errors[-1].strip()[:200]})"
    print(serve_instructions(p, why=why))
    return 0
