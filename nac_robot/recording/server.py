"""rerun's web viewer as a server on 127.0.0.1: ports, starting, waiting until it answers, stopping.

The server is the ``rerun`` binary of the ``rerun_cli`` package (not the venv's ``rerun`` console
script, a Python wrapper whose child outlives it), started in its own process group; stopping it
kills the group (SIGTERM, then SIGKILL) and waits until no process of it is left.

Ports: a port given as 0 is picked free by the OS. A port that is taken is a one-line
:class:`PortInUseError`, never rerun's own "Address already in use" panic; a free port taken by
another program between the check and rerun's start makes the server exit at once, and
:meth:`WebViewerServer.start` then tries again with fresh free ports (only for ports it picked).
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import tempfile
import time
import urllib.error
import urllib.parse
import urllib.request
from pathlib import Path

from nac_robot.errors import InvalidInputError, NacRobotError
from nac_robot.recording.common import LOOPBACK, rerun_executable

DEFAULT_WEB_PORT = 9090
"""rerun's own default port of the web viewer's page."""
DEFAULT_GRPC_PORT = 9876
"""rerun's own default port of its gRPC data server."""


class PortInUseError(NacRobotError):
    """A port asked for on 127.0.0.1 is taken by another program."""


class ViewerStartError(NacRobotError):
    """The viewer server did not start (or stopped at once)."""


def free_port() -> int:
    """A TCP port on 127.0.0.1 that is free now (the OS picks it)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((LOOPBACK, 0))
        return int(s.getsockname()[1])


def port_is_free(port: int) -> bool:
    """Whether a TCP server could bind ``port`` on 127.0.0.1 now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind((LOOPBACK, int(port)))
        except OSError:
            return False
    return True


def resolve_port(port: int | None, default: int, option: str) -> tuple[int, bool]:
    """The port to use and whether it was picked here (free, so it may be replaced on a retry).

    ``port`` None is ``default`` if that is free, else a free one; 0 is a free one; a number must
    be free (else :class:`PortInUseError`). ``option`` names the flag in messages (``--web-port``).
    """
    if port is None:
        return (default, False) if port_is_free(default) else (free_port(), True)
    if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
        raise InvalidInputError(f"{option} must be a port number in 0..65535, got {port!r}")
    if port == 0:
        return free_port(), True
    if not port_is_free(port):
        raise PortInUseError(
            f"port {port} on 127.0.0.1 is in use by another program; choose another with "
            f"{option} PORT, or {option} 0 for a free one"
        )
    return port, False


def viewer_url(web_port: int, grpc_port: int, *, host: str = "localhost") -> str:
    """The page of the web viewer that opens the served recording."""
    data = urllib.parse.quote(f"rerun+http://localhost:{grpc_port}/proxy", safe="")
    return f"http://{host}:{web_port}/?url={data}"


def serve_web_command(path: str | Path, *, web_port: int, grpc_port: int) -> list[str]:
    """The command serving ``path`` with rerun's bundled web viewer on 127.0.0.1 only."""
    exe, rrd = str(rerun_executable()), str(Path(path).resolve())
    ports = ["--web-viewer-port", str(web_port), "--port", str(grpc_port)]
    return [exe, "--serve-web", "--bind", LOOPBACK, *ports, rrd]


def stop_group(proc: subprocess.Popen, *, grace_s: float = 5.0) -> None:
    """Stop a process started with ``start_new_session=True`` and every process of its group:
    SIGTERM, then after ``grace_s`` [s] SIGKILL; returns once no process of the group is left."""
    for sig, wait_s in ((signal.SIGTERM, grace_s), (signal.SIGKILL, 5.0)):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            break
        deadline = time.monotonic() + wait_s
        gone = False
        while time.monotonic() < deadline and not gone:
            proc.poll()  # reap the leader so the group check can see it gone
            try:
                os.killpg(proc.pid, 0)
                time.sleep(0.05)
            except ProcessLookupError:
                gone = True
        if gone:
            break
    try:
        proc.wait(timeout=5.0)
    except subprocess.TimeoutExpired:  # pragma: no cover (SIGKILL was sent)
        pass


class WebViewerServer:
    """``rerun --serve-web`` for one ``.rrd`` file on 127.0.0.1; a context manager. The page's
    ``web_port`` and the data server's ``grpc_port`` are chosen as :func:`resolve_port` says
    (defaults 9090 and 9876); ``start_timeout_s`` [s] is how long to wait for both to answer,
    ``attempts`` the tries with fresh ports when the server exits at start (ports picked here)."""

    def __init__(
        self,
        path: str | Path,
        *,
        web_port: int | None = 0,
        grpc_port: int | None = 0,
        start_timeout_s: float = 60.0,
        attempts: int = 3,
    ) -> None:
        self.path = Path(path).resolve()
        if not self.path.is_file():
            raise InvalidInputError(f"recording {self.path} does not exist")
        self._asked = (web_port, grpc_port)
        self.start_timeout_s = float(start_timeout_s)
        self.attempts = max(1, int(attempts))
        self.web_port = self.grpc_port = 0
        self.proc: subprocess.Popen | None = None
        self._log = tempfile.TemporaryFile(prefix="nac_robot_rerun_web_")

    @property
    def url(self) -> str:
        """The page that opens the served recording."""
        return viewer_url(self.web_port, self.grpc_port, host=LOOPBACK)

    def log_tail(self, n_chars: int = 600) -> str:
        """The end of the server's output."""
        self._log.seek(0)
        return self._log.read().decode(errors="replace")[-n_chars:].strip()

    def _ports(self) -> bool:
        """Resolve the ports; returns whether both were picked here (a retry may pick others)."""
        self.web_port, picked_web = resolve_port(self._asked[0], DEFAULT_WEB_PORT, "--web-port")
        self.grpc_port, picked_grpc = resolve_port(self._asked[1], DEFAULT_GRPC_PORT, "--grpc-port")
        while self.grpc_port == self.web_port:
            self.grpc_port, picked_grpc = free_port(), True
        return picked_web and picked_grpc

    def start(self) -> WebViewerServer:
        """Start the server and wait until its page and its data port answer (else
        :class:`PortInUseError` or, past ``start_timeout_s``, :class:`ViewerStartError`)."""
        for attempt in range(self.attempts):
            retry = self._ports()
            self._log.seek(0)
            self._log.truncate()
            self.proc = subprocess.Popen(
                serve_web_command(self.path, web_port=self.web_port, grpc_port=self.grpc_port),
                stdin=subprocess.DEVNULL,
                stdout=self._log,
                stderr=subprocess.STDOUT,
                start_new_session=True,
            )
            if self._wait_ready():
                return self
            self.stop()
            if not retry or attempt == self.attempts - 1:
                break
        why = (self.log_tail(300).splitlines() or ["no output"])[-1]
        if "Address already in use" in self.log_tail():
            raise PortInUseError(
                f"port {self.web_port} or {self.grpc_port} on 127.0.0.1 was taken by another "
                "program as the viewer started; try again, or choose other ports"
            )
        raise ViewerStartError(f"rerun --serve-web did not start on 127.0.0.1: {why}")

    def _wait_ready(self) -> bool:
        assert self.proc is not None
        deadline = time.monotonic() + self.start_timeout_s
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                return False
            try:
                with urllib.request.urlopen(f"http://{LOOPBACK}:{self.web_port}/", timeout=2):
                    pass
                with socket.create_connection((LOOPBACK, self.grpc_port), timeout=2):
                    return True
            except (urllib.error.URLError, OSError):
                time.sleep(0.2)
        return False

    def wait(self) -> int:
        """Block until the server exits (it runs in its own session: Ctrl-C in the terminal
        reaches only this process, whose :meth:`stop` then ends the server)."""
        assert self.proc is not None
        return self.proc.wait()

    def stop(self) -> None:
        """Kill the server's process group and wait for it. Idempotent."""
        if self.proc is not None:
            stop_group(self.proc)
            self.proc = None

    def __enter__(self) -> WebViewerServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
        self._log.close()
