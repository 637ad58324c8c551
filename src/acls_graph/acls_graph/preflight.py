"""Checks made before a tool starts anything: output directories it can write, a free live-view port, a ROS
log directory. Each answers with a sentence naming the path, port or variable, so that a main can end in one
clear line instead of a traceback half-way through a run.
"""
from __future__ import annotations

import errno
import os
import socket
import sys
import tempfile
from pathlib import Path


def directory_problem(path: Path, what: str) -> str | None:
    """Why `path` cannot be (made and) written as a directory, or None. Makes nothing."""
    path = Path(path)
    probe = path
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if probe.exists() and not probe.is_dir():
        where = "" if probe == path else f" ({probe} on its way)"
        return f"{path}: {what} must be a directory, and is a file{where}"
    if not os.access(probe, os.W_OK | os.X_OK):
        where = "" if probe == path else f" (its parent {probe} is not writable)"
        return f"{path}: {what} is not writable{where}"
    return None


def port_problem(port: int, host: str) -> str | None:
    """Why the live view could not serve on `host`:`port` (taken by another program), or None. Port 0 is any."""
    if port == 0:
        return None
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)     # a port in TIME_WAIT is free to serve on
        try:
            s.bind((host, port))
        except OSError as error:
            if error.errno == errno.EADDRINUSE:
                return f"port {port} on {host} is in use by another program: choose another (--live PORT)"
            return f"port {port} on {host}: {error.strerror}"
    return None


def ros_log_dir(environ: dict | None = None) -> Path:
    """Where rcl writes its logs: ROS_LOG_DIR, else ROS_HOME/log, else ~/.ros/log."""
    env = os.environ if environ is None else environ
    if env.get("ROS_LOG_DIR"):
        return Path(env["ROS_LOG_DIR"]).expanduser()
    if env.get("ROS_HOME"):
        return Path(env["ROS_HOME"]).expanduser() / "log"
    return Path(env.get("HOME") or Path.home()) / ".ros" / "log"


def _usable(path: Path) -> bool:
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path):
            return True
    except OSError:
        return False


def ensure_ros_log_dir() -> Path:
    """A ROS log directory rcl can write (rclpy.init fails without one): the usual one, or else a private one
    under the temporary directory, set as ROS_LOG_DIR for this process and the nodes it starts (a warning
    says so). OSError naming ROS_LOG_DIR when neither can be written."""
    wanted = ros_log_dir()
    if _usable(wanted):
        return wanted
    fallback = Path(tempfile.gettempdir()) / f"acls-ros-log-{os.getuid()}"
    if not _usable(fallback):
        raise OSError(errno.EACCES, f"the ROS log directory {wanted} cannot be written, nor {fallback}: set "
                                    "ROS_LOG_DIR to a writable directory")
    os.environ["ROS_LOG_DIR"] = str(fallback)
    print(f"warning: the ROS log directory {wanted} cannot be written; logging to {fallback} (set ROS_LOG_DIR "
          "to choose)", file=sys.stderr)
    return fallback
