"""Start a private Xvfb on a free display number, for window tests and benchmarks.

``-displayfd`` makes the server pick an unused display itself and write its number to
a pipe once it accepts connections: no guessed numbers, no races with other servers,
no sleeping until it is up.
"""

from __future__ import annotations

import os
import select
import shutil
import subprocess
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import IO

START_TIMEOUT_S = 20.0


class XvfbError(RuntimeError):
    """Xvfb is missing or did not start; the message says which."""


@dataclass
class Xvfb:
    display: str  # e.g. ":3"
    process: subprocess.Popen
    log: IO[bytes]  # the server's stderr, in a file: a pipe nobody reads could fill and block


def start_xvfb(screen: tuple[int, int] = (1920, 1080)) -> Xvfb:
    """Start Xvfb with one 24-bit screen of ``screen`` pixels; stop it with :func:`stop_xvfb`."""
    binary = shutil.which("Xvfb")
    if binary is None:
        raise XvfbError("Xvfb is not installed (Debian: apt-get install -y xvfb)")
    log = tempfile.TemporaryFile()
    read_fd, write_fd = os.pipe()
    try:
        process = subprocess.Popen(
            [
                binary,
                "-displayfd",
                str(write_fd),
                "-screen",
                "0",
                f"{screen[0]}x{screen[1]}x24",
                "-nolisten",
                "tcp",
                "-noreset",
            ],
            pass_fds=(write_fd,),
            stdout=subprocess.DEVNULL,
            stderr=log,
        )
    finally:
        os.close(write_fd)
    try:
        number = _read_display_number(read_fd, process, log)
    except BaseException:
        log.close()
        raise
    finally:
        os.close(read_fd)
    return Xvfb(f":{number}", process, log)


def _read_display_number(fd: int, process: subprocess.Popen, log: IO[bytes]) -> int:
    data = b""
    while not data.endswith(b"\n"):
        ready, _, _ = select.select([fd], [], [], START_TIMEOUT_S)
        if not ready:
            process.kill()
            raise XvfbError(f"Xvfb did not report a display within {START_TIMEOUT_S:.0f} s")
        chunk = os.read(fd, 64)
        if not chunk:
            process.wait(timeout=5)
            log.seek(0)
            err = log.read().decode(errors="replace")
            raise XvfbError(f"Xvfb exited with status {process.returncode}: {err.strip()}")
        data += chunk
    return int(data.strip())


def stop_xvfb(server: Xvfb) -> None:
    terminate(server.process)
    server.log.close()


def terminate(process: subprocess.Popen, timeout: float = 10.0) -> None:
    """Ask a process to end; kill it if it has not within ``timeout`` seconds."""
    if process.poll() is not None:
        return
    process.terminate()
    try:
        process.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait(timeout=timeout)


@contextmanager
def xvfb(screen: tuple[int, int] = (1920, 1080)) -> Iterator[Xvfb]:
    server = start_xvfb(screen)
    try:
        yield server
    finally:
        stop_xvfb(server)
