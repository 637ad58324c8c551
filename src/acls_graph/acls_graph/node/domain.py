"""Graphs apart on one machine: a DDS domain of one's own (`DomainLease`), a run's own frame on the lock-step
messages (`run_frame`), and what another graph on the same domain looks like (`foreign_publishers`).

Two graphs on one DDS domain answer each other's steps: a sim takes the other
supervisor's command for its step, a launcher the other run's touchdown. So:

- A launch without an explicit domain takes a free one for the run. Leases are
  advisory file locks (flock) on one file per domain id in a directory every
  user of the machine can write (LOCK_DIR), so they hold across processes and
  users and the kernel releases them when the holder exits, even killed. The
  lease's file stays open in every node process the launcher starts, so that
  the domain is not given out again while one of them lingers. Domain 0 (what
  ROS uses when nothing is set) is left to people running ROS by hand.
- Every run has an id; the sim stamps its states' header.frame_id with the
  run's frame (`run_frame`), every answer copies the header it answers, and a
  node given a run id takes no lock-step message or result of another frame
  (`acls_graph.node.qos.subscription` drops and counts them).
- With an explicit domain the user's choice stands, and the launcher refuses
  the run before step 0 when another graph is there. A launcher marks the
  domain it flies on (`DomainFlight`, a second lock file per id, whether or not
  it leased the domain), so another acls launch on this machine is known at
  once; DDS discovery (`foreign_publishers`) names it, and finds graphs from
  elsewhere, which no lock can see.
"""
from __future__ import annotations

import fcntl
import os
import stat
import tempfile
from pathlib import Path

DOMAIN_IDS = range(1, 233)      # Fast DDS maps a domain id to UDP ports; ids up to 232 are valid
LOCK_DIR = Path(tempfile.gettempdir()) / "acls-domains"
WORLD = "world"                 # the frame of a graph without a run id (nodes started by hand)


class DomainLease:
    """An exclusive DDS domain id among everything that leases here (launches, tests, campaign workers) on this
    machine; `release()` or use as a context manager. `DomainLease(7)` leases that id or raises DomainBusy."""

    _next: int | None = None    # where this process's next lease starts looking
    SUFFIX = ".lock"
    HELD = "leased by another acls process"

    def __init__(self, domain_id: int | None = None, ids: range = DOMAIN_IDS):
        self._fd: int | None = None
        if domain_id is not None:
            if not self._take(domain_id):
                raise DomainBusy(domain_id, self.HELD)
            return
        # Start at a pid-dependent id so that concurrent launches rarely contend for the same lock first, and
        # go on from this process's last lease: a graph never starts on the domain the one before it used,
        # where Fast DDS state of processes that were killed (shared-memory ports) may still be about.
        ids = list(ids)
        start = os.getpid() % len(ids) if DomainLease._next is None else DomainLease._next
        for candidate in ids[start:] + ids[:start]:
            if self._take(candidate):
                DomainLease._next = (ids.index(candidate) + 1) % len(ids)
                return
        raise RuntimeError(f"no free DDS domain id in {ids[0]}..{ids[-1]} (leases in {LOCK_DIR})")

    def _take(self, domain_id: int) -> bool:
        _lock_dir()
        path = LOCK_DIR / f"{domain_id}{self.SUFFIX}"
        try:        # read-only is enough for flock, and works on a lock file another user created
            fd = os.open(path, os.O_RDONLY | os.O_CREAT, 0o666)
        except PermissionError:
            return False
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            return False
        self.domain_id, self._fd = domain_id, fd
        return True

    def fileno(self) -> int:
        """The lease's open file: a child process given it (Popen pass_fds) holds the lease until it exits too."""
        if self._fd is None:
            raise ValueError("the lease was released")
        return self._fd

    def release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)        # the last open copy closed drops the lock
            self._fd = None

    def __enter__(self) -> int:
        return self.domain_id

    def __exit__(self, *exc) -> None:
        self.release()


class DomainFlight(DomainLease):
    """A graph flies on this domain: held by its launcher (and its node processes) for the run, whoever leased
    the domain. `DomainFlight(7)` raises DomainBusy while another acls graph of this machine flies on 7."""

    SUFFIX = ".flight.lock"
    HELD = "flown on by another acls graph"


class DomainBusy(RuntimeError):
    def __init__(self, domain_id: int, held: str = DomainLease.HELD):
        super().__init__(f"DDS domain {domain_id} is {held} on this machine")
        self.domain_id = domain_id


def _lock_dir() -> None:
    """LOCK_DIR, writable by every user (sticky, like /tmp): a lease must hold against other users' runs too."""
    try:
        LOCK_DIR.mkdir(mode=0o1777)
        os.chmod(LOCK_DIR, 0o1777)      # mkdir's mode is cut by the umask
    except FileExistsError:
        pass
    if not stat.S_ISDIR(os.stat(LOCK_DIR).st_mode):
        raise RuntimeError(f"{LOCK_DIR} is not a directory")


def run_frame(run_id: str) -> str:
    """The header.frame_id of a run's lock-step messages and result ("world" for a graph without a run id)."""
    return WORLD if not run_id else f"{WORLD}_{run_id}"


def node_frame(node) -> str:
    """The frame a node stamps the run's messages with (its run's, given a run id by declare_settings)."""
    return node.__dict__.get("run_frame") or WORLD


def own_run_only(node, topic_name: str, callback):
    """`callback` for the messages of the node's own run only (any message when it has no run id); another
    frame's are counted in node.foreign (topic -> count), the first of each topic logged."""
    counts = node.__dict__.setdefault("foreign", {})

    def receive(msg) -> None:
        frame = node.__dict__.get("run_frame")
        if frame is not None and msg.header.frame_id != frame:
            counts[topic_name] = counts.get(topic_name, 0) + 1
            if counts[topic_name] == 1:
                node.get_logger().warning(
                    f"ignored a message on {topic_name} of frame {msg.header.frame_id!r}, not this run's "
                    f"({frame!r}): another graph is on this DDS domain (its messages are counted, never taken)")
            return
        callback(msg)

    return receive


def foreign_publishers(node, topics) -> list[str]:
    """What publishes on `topics` from outside `node` (nodes of another graph on its domain), as
    'NODE publishing TOPIC' (node names with their namespace)."""
    own = node.get_fully_qualified_name()
    seen = []
    for topic in topics:
        for info in node.get_publishers_info_by_topic(topic.name):
            name = f"{info.node_namespace.rstrip('/')}/{info.node_name}"
            if "_UNKNOWN_" in name:     # its endpoint discovered before its node's name
                name = "a node (name not known yet)"
            if name != own:
                seen.append(f"{name} publishing {topic.name}")
    return sorted(set(seen))
