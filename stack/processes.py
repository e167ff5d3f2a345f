"""The stack's processes: started in a session of their own, recorded with their start time,
and signalled only if the recorded process is still the one running (a PID the system has
given to another process since is left alone)."""

from __future__ import annotations

import errno
import os
import signal
import socket
import subprocess
import time
from pathlib import Path

from stack.credentials import write_private


def start_time(pid: int) -> str | None:
    """The process's start time in clock ticks since boot (/proc/PID/stat field 22); None
    when no such process runs. A zombie (exited, not yet reaped by its parent: a stack
    started by a process that is still alive, as in the tests) counts as ended."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = stat.rsplit(")", 1)[1].split()
    return None if fields[0] == "Z" else fields[19]


def record(pid_file: Path, pid: int) -> None:
    write_private(pid_file, f"{pid} {start_time(pid)}\n")


def recorded_pid(pid_file: Path) -> int | None:
    """The recorded process if it still runs and is the same process (same start time)."""
    if not pid_file.exists():
        return None
    parts = pid_file.read_text().split()
    pid = int(parts[0])
    started = parts[1] if len(parts) > 1 else None
    if start_time(pid) is None or (started is not None and start_time(pid) != started):
        return None
    return pid


def spawn(command: list[str], env: dict[str, str], log: Path, pid_file: Path) -> int:
    log.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
    with log.open("ab") as handle:
        os.chmod(log, 0o600)
        process = subprocess.Popen(
            command, stdout=handle, stderr=subprocess.STDOUT, env=env, start_new_session=True
        )
    record(pid_file, process.pid)
    return process.pid


def stop(pid_file: Path, grace: float = 30.0) -> bool:
    """SIGTERM the recorded process group, SIGKILL it after ``grace`` seconds; whether there
    was one (a stale record, whose PID now names another process, is removed untouched)."""
    pid = recorded_pid(pid_file)
    if pid is None:
        pid_file.unlink(missing_ok=True)
        return False
    os.killpg(pid, signal.SIGTERM)
    deadline = time.monotonic() + grace
    while recorded_pid(pid_file) is not None and time.monotonic() < deadline:
        time.sleep(0.5)
    if recorded_pid(pid_file) is not None:
        os.killpg(pid, signal.SIGKILL)
    pid_file.unlink(missing_ok=True)
    return True


def port_taken(host: str, port: int) -> bool:
    """Whether something listens on (or holds) ``host:port``."""
    with socket.socket() as sock:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind((host, port))
        except OSError as error:
            return error.errno in (errno.EADDRINUSE, errno.EACCES)
    return False
