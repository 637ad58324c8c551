"""The node graph split over two "hosts" still lands the paper scenario exactly as the ROS-free runner does.

Two network namespaces joined by a veth pair stand in for two machines: the
sim and the recorder run in namespace A, guidance, LQTI, MPC and the
supervisor in namespace B. Fast DDS is restricted to its UDPv4 transport
(FASTDDS_BUILTIN_TRANSPORTS=UDPv4: the namespaces still share /dev/shm, and
the shared-memory transport must not carry the data whatever Fast DDS decides
about the two sides being one host), and the veth byte counters show that the
run's traffic crossed the link.

Needs root (CAP_NET_ADMIN, CAP_SYS_ADMIN) and iproute2 (marker `root`); skipped otherwise. The DDS domain is
leased from tests/harness.py like every other ROS test's.
"""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

import pytest

from acls_bringup import launcher
from acls_graph.recording import read_run
from acls_graph.topics import TOUCHDOWN, UAV_STATE
from harness import wait_until

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.root]

PID = os.getpid()
NS_A, NS_B = f"acls-a-{PID}", f"acls-b-{PID}"
VETH_A, VETH_B = f"aclsa{PID}", f"aclsb{PID}"   # interface names: at most 15 characters
ADDR_A, ADDR_B = "10.231.7.1/24", "10.231.7.2/24"   # exists only inside the two namespaces
SIDE_A = (launcher.SIM, launcher.RECORDER)
SIDE_B = (launcher.GUIDANCE, launcher.LQTI, launcher.MPC, launcher.SUPERVISOR)
RESULT_TIMEOUT = 90.0     # s wall, launch to the recorder's exit
RECORDER_GRACE = 15.0     # s the recorder gets to exit by itself after the run ended (as the launcher waits)
# Per lock-step step, each direction carries far more than this (A -> B: the UAV state, deck state and
# /clock to four processes; B -> A: guidance, two commands, the MPC diagnostics, the chosen command and the
# supervisor status): with these bytes a step the graph's data, not just discovery, crossed the veth.
MIN_BYTES_PER_STEP = 500


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    proc = subprocess.run(["ip", *args], capture_output=True, text=True, timeout=20)
    if check and proc.returncode != 0:
        raise RuntimeError(f"ip {' '.join(args)} failed ({proc.returncode}): {proc.stderr.strip()}")
    return proc


def _veth_bytes(namespace: str, interface: str) -> tuple[int, int]:
    """(rx_bytes, tx_bytes) of an interface inside a namespace."""
    stats = json.loads(_ip("-n", namespace, "-s", "-j", "link", "show", "dev", interface).stdout)[0]["stats64"]
    return int(stats["rx"]["bytes"]), int(stats["tx"]["bytes"])


@pytest.fixture
def two_hosts():
    """Namespaces A and B joined by a veth pair (A: ADDR_A, B: ADDR_B), removed afterwards whatever happened."""
    if shutil.which("ip") is None:
        pytest.skip("iproute2's `ip` is not installed: cannot create network namespaces")
    if os.geteuid() != 0:
        pytest.skip("not root: creating network namespaces and a veth pair needs CAP_NET_ADMIN/CAP_SYS_ADMIN")
    created = []
    try:
        for namespace in (NS_A, NS_B):
            proc = _ip("netns", "add", namespace, check=False)
            if proc.returncode != 0:
                pytest.skip(f"`ip netns add` failed: {proc.stderr.strip()} (no privilege for network namespaces?)")
            created.append(namespace)
        proc = _ip("link", "add", VETH_A, "type", "veth", "peer", "name", VETH_B, check=False)
        if proc.returncode != 0:
            pytest.skip(f"cannot create a veth pair: {proc.stderr.strip()}")
        for namespace, interface, address in ((NS_A, VETH_A, ADDR_A), (NS_B, VETH_B, ADDR_B)):
            _ip("link", "set", interface, "netns", namespace)
            _ip("-n", namespace, "addr", "add", address, "dev", interface)
            _ip("-n", namespace, "link", "set", "lo", "up")
            _ip("-n", namespace, "link", "set", interface, "up")
            # Fast DDS discovers by multicast (239.255.0.1): without a route the namespace cannot send it
            _ip("-n", namespace, "route", "add", "224.0.0.0/4", "dev", interface)
        _wait_link_up()
        yield {"A": (NS_A, VETH_A), "B": (NS_B, VETH_B)}
    finally:
        for namespace in created:
            _ip("netns", "del", namespace, check=False)     # deleting a namespace deletes its veth end
        if _ip("link", "show", "dev", VETH_A, check=False).returncode == 0:   # never moved: still here
            _ip("link", "del", VETH_A, check=False)


def _link_states() -> dict[str, str]:
    return {dev: json.loads(_ip("-n", ns, "-j", "link", "show", "dev", dev).stdout)[0]["operstate"]
            for ns, dev in ((NS_A, VETH_A), (NS_B, VETH_B))}


def _wait_link_up(timeout: float = 5.0) -> None:
    """Both veth ends report operstate UP (a veth end is up only once its peer is)."""
    wait_until(lambda: all(state == "UP" for state in _link_states().values()), timeout,
               lambda: f"the veth pair to come up: {_link_states()}", poll=0.05)


def _node_env(domain_id: int) -> dict[str, str]:
    env = dict(os.environ)
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["RMW_IMPLEMENTATION"] = "rmw_fastrtps_cpp"
    env["FASTDDS_BUILTIN_TRANSPORTS"] = "UDPv4"          # no shared-memory transport: DDS over the network
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SUBNET"      # not localhost-only, whatever the caller's environment
    for name in ("ROS_LOCALHOST_ONLY", "ROS_STATIC_PEERS", "ROS_DISCOVERY_SERVER", "FASTDDS_DEFAULT_PROFILES_FILE",
                 "FASTRTPS_DEFAULT_PROFILES_FILE", "RMW_FASTRTPS_USE_QOS_FROM_XML"):
        env.pop(name, None)
    return env


def _tail(path: Path, lines: int = 25) -> str:
    try:
        return "\n".join(path.read_text(errors="replace").splitlines()[-lines:])
    except OSError:
        return ""


def _stop(processes: dict[str, subprocess.Popen], grace: float = 5.0) -> None:
    """SIGINT every process started (the recorder last, so that it finishes its file), then kill what is left."""
    order = [n for n in processes if n != launcher.RECORDER.name] + \
        ([launcher.RECORDER.name] if launcher.RECORDER.name in processes else [])
    for name in order:
        if processes[name].poll() is None:
            processes[name].send_signal(signal.SIGINT)
    deadline = time.monotonic() + grace
    for name in order:
        process = processes[name]
        try:
            process.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            try:
                os.killpg(process.pid, signal.SIGKILL)     # its own session (start_new_session): only what we started
            except ProcessLookupError:
                pass
            process.wait()


def _run_ended(log: Path) -> bool:
    text = log.read_text(errors="replace") if log.exists() else ""
    return "run ended" in text


def test_graph_split_over_two_network_namespaces_lands_as_the_runner(two_hosts, domain_id, paper_flights, paper,
                                                                      tmp_path):
    assert paper.controller.kind == "lqti+mpc"
    core = paper_flights["lqti+mpc"]
    assert core.outcome == "touchdown"

    specs = launcher.graph_nodes(paper, record=True)
    assert {s.name for s in specs} == {s.name for s in (*SIDE_A, *SIDE_B)}
    mcap = tmp_path / "run.mcap"
    uav_subscribers = len(specs) - 1                    # as the launcher: every node but the sim (5)
    namespace_of = {**{s.name: two_hosts["A"][0] for s in SIDE_A}, **{s.name: two_hosts["B"][0] for s in SIDE_B}}
    commands = {spec.name: ["ip", "netns", "exec", namespace_of[spec.name], launcher.executable(spec),
                            *launcher.ros_args(spec, launcher.node_overrides(
                                spec, "paper", paper.controller.kind, True, 1.0, uav_subscribers, mcap))]
                for spec in specs}
    env = _node_env(domain_id)
    logs = {name: tmp_path / f"{name}.log" for name in commands}
    ns_b, veth_b = two_hosts["B"]
    rx0, tx0 = _veth_bytes(ns_b, veth_b)

    processes: dict[str, subprocess.Popen] = {}
    recorder = launcher.RECORDER.name

    def run_over() -> bool:
        """The recorder has exited or has seen the run end; a node exiting before that fails the test."""
        ended = _run_ended(logs[recorder])
        for name, process in processes.items():
            if name != recorder and process.poll() is not None and not ended:
                pytest.fail(f"{name} exited with code {process.returncode} before the run ended:\n"
                            + _tail(logs[name]))
        return ended or processes[recorder].poll() is not None

    try:
        for name, command in commands.items():
            with open(logs[name], "w") as log:
                processes[name] = subprocess.Popen(command, env=env, stdout=log, stderr=subprocess.STDOUT,
                                                   start_new_session=True)
        wait_until(run_over, RESULT_TIMEOUT, lambda: "the run to end; sim log:\n" + _tail(logs[launcher.SIM.name])
                   + "\nrecorder log:\n" + _tail(logs[recorder]), poll=0.05)
        try:
            processes[recorder].wait(timeout=RECORDER_GRACE)
        except subprocess.TimeoutExpired:
            # a recorder that does not exit on completion: finish its file with SIGINT, as the launcher does
            processes[recorder].send_signal(signal.SIGINT)
            processes[recorder].wait(timeout=10)
    finally:
        _stop(processes)
    rx1, tx1 = _veth_bytes(ns_b, veth_b)

    assert processes[recorder].returncode == 0, _tail(logs[recorder])
    run = read_run(mcap)
    assert run.complete, run.problem
    results = [msg for _, msg in run.messages[TOUCHDOWN.name]]
    assert len(results) == 1, results
    result = results[0]
    assert result.outcome_name == "touchdown", result.reason
    # Bit-identical across the network too: the same cores on the same float64 values, CDR carries them exactly.
    # (A node that gives up waiting for an answer after its wall-clock timeout changes the flight: its warnings
    # are shown.)
    warnings = "\n".join(line for name in logs for line in logs[name].read_text(errors="replace").splitlines()
                         if "[WARN]" in line or "[ERROR]" in line)
    assert result.vertical_error == core.touchdown.vertical_error, warnings
    assert result.step == core.touchdown.step, warnings
    assert result.mode_switch_step == core.mode_switch_step, warnings
    assert len(run.messages[UAV_STATE.name]) >= core.touchdown.step + 1   # every state up to the result's step

    # The graph's traffic went over the veth: B received the states, A the commands (B's tx is A's rx).
    steps = int(result.step) + 1
    received, sent = rx1 - rx0, tx1 - tx0
    print(f"\nveth {veth_b} in {ns_b}: rx {received} B, tx {sent} B over {steps} steps "
          f"({received / steps:.0f} / {sent / steps:.0f} B a step)")
    assert received >= steps * MIN_BYTES_PER_STEP, (received, steps)
    assert sent >= steps * MIN_BYTES_PER_STEP, (sent, steps)
