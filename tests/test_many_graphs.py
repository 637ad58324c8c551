"""Many graphs on one machine: each launch on a domain of its own, another graph on a chosen domain refused before
step 0, and a message of another graph never taken as an answer.

- Domain leases (`acls_graph.node.domain.DomainLease`) exclude each other across processes, and the kernel drops
  one when its holder is killed.
- A sim given a run id flies only its own run's commands: a command of another frame for its step is ignored and
  counted, and the step waits for its own.
- Two launches at once with ROS_DOMAIN_ID unset: each leases a domain of its own, says which (printed, in the
  JSON), and lands exactly as the runner does its scenario.
- A second launch on a domain where a graph flies is refused before step 0, naming what it saw there; the first
  lands unchanged.
"""
from __future__ import annotations

import os
import re
import signal
import subprocess
import sys

import pytest

from acls_bringup.launcher.cli import VERDICT_STATUS
from acls_graph.node.domain import DomainBusy, DomainLease, run_frame
from harness import Launch, Probe, launched, ros_graph, wait_until

pytestmark = pytest.mark.ros


def test_a_leased_domain_is_not_given_to_another_process_until_its_holder_is_killed():
    with DomainLease() as held:
        script = ("import sys; from acls_graph.node.domain import DomainLease, DomainBusy\n"
                  f"try:\n    DomainLease({held})\nexcept DomainBusy as e:\n    print('busy:', e); sys.exit(0)\n"
                  "sys.exit(1)")
        other = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
        assert other.returncode == 0 and f"DDS domain {held} is leased" in other.stdout, other.stderr
        with pytest.raises(DomainBusy):
            DomainLease(held)
    # a holder killed outright: its lease goes with it
    holder = subprocess.Popen([sys.executable, "-c", "import sys, time; from acls_graph.node.domain import "
                               "DomainLease; lease = DomainLease(); print(lease.domain_id, flush=True); "
                               "time.sleep(60)"], stdout=subprocess.PIPE, text=True)
    try:
        domain = int(holder.stdout.readline())
        with pytest.raises(DomainBusy):
            DomainLease(domain)
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
    DomainLease(domain).release()


def test_a_sim_with_a_run_id_ignores_and_counts_another_graphs_command(domain_id):
    from acls_msgs.msg import ControlCommand
    from rclpy.parameter import Parameter

    from acls_graph import topics
    from acls_sim.nodes.sim_node import SimNode

    ours, theirs = run_frame("0a0a0a0a"), run_frame("0b0b0b0b")
    with ros_graph(domain_id) as g:
        sim = g.add(SimNode(context=g.ctx, parameter_overrides=[
            Parameter("run_id", value="0a0a0a0a"), Parameter("min_subscribers", value=1),
            Parameter("liveliness_lease", value=0.0)]))
        probe = Probe(g, publish=[topics.COMMAND], subscribe=[topics.UAV_STATE])
        probe.wait_matched()
        first = probe.wait_for(topics.UAV_STATE, 0)
        assert first.header.frame_id == ours
        command = ControlCommand(header=first.header, step=0, throttle=float(sim.plant.applied[0]),
                                 elevator=float(sim.plant.applied[1]), controller="lqti")
        command.header.frame_id = theirs
        probe.publish(topics.COMMAND, command)
        g.spin_until(lambda: sim.foreign.get(topics.COMMAND.name) == 1, what="the foreign command counted")
        g.spin_for(0.2)
        assert probe.steps(topics.UAV_STATE) == [0] and sim.plant.step == 0     # not flown
        command.header.frame_id = ours
        probe.publish(topics.COMMAND, command)
        assert probe.wait_for(topics.UAV_STATE, 1).header.frame_id == ours       # its own run's is
        assert sim.foreign == {topics.COMMAND.name: 1}


def launch_default_domain(runs, *args: str) -> Launch:
    assert not os.environ.get("ROS_DOMAIN_ID")
    return Launch(runs, None, *args, timeout=120.0)


@pytest.mark.slow
def test_two_launches_at_once_on_default_domains_each_land_as_the_runner(tmp_path, paper_flights):
    from acls_control.runner import fly
    from acls_sim.scenario import shipped_scenario

    window = shipped_scenario("wave_off_window")
    runs = [launch_default_domain(tmp_path / "paper", "--controller", "lqti", "--no-record"),
            launch_default_domain(tmp_path / "window", "--scenario", "wave_off_window", "--no-record")]
    try:
        codes = [run.communicate() for run in runs]
    finally:
        for run in runs:
            run.kill()
    paper, other = (run.printed for run in runs)
    assert paper["result"] == paper_flights["lqti"].result.to_dict(), runs[0].report()
    assert codes[0] == VERDICT_STATUS[paper["result"]["verdict"]] == 4, runs[0].report()   # the paper's LQTI bolters
    assert other["result"] == fly(window).result.to_dict(), runs[1].report()
    assert paper["domain_leased"] and other["domain_leased"]
    assert paper["domain_id"] != other["domain_id"] and paper["run_id"] != other["run_id"]
    for run, printed in zip(runs, (paper, other), strict=True):
        assert f"domain: {printed['domain_id']} (free, leased for this run" in run.stdout
        assert printed["foreign_messages"] == {}


@pytest.mark.slow
def test_a_second_graph_on_a_chosen_domain_is_refused_before_step_0_and_the_first_lands_unchanged(
        tmp_path, paper_flights):
    with launched(tmp_path / "first", "--controller", "lqti", "--no-record", timeout=120.0) as first:
        first.wait_for_step(1)
        second = Launch(tmp_path / "second", first.domain_id, "--controller", "lqti", "--no-record",
                        timeout=60.0, shared=True)
        try:
            code = second.communicate()
        finally:
            second.kill()
        assert code == 1, second.report()
        assert f"another graph is on DDS domain {first.domain_id}" in second.stderr, second.report()
        # what it saw: the first graph's publishers (named once discovery has their nodes' names too)
        assert re.search(r"(/\w+_node|/recorder|a node \(name not known yet\)) publishing /(acls/|clock)",
                         second.stderr)
        assert "refused before step 0" in second.stderr
        assert "Traceback" not in second.stderr and "{" not in second.stdout
        wait_until(lambda: first.proc.poll() is not None, 120.0, "the first run's end")
        code = first.communicate()
        printed = first.printed
        assert code == VERDICT_STATUS[printed["result"]["verdict"]] == 4, first.report()    # the LQTI bolters
    assert printed["result"] == paper_flights["lqti"].result.to_dict()
    assert printed["foreign_messages"] == {} and not printed["domain_leased"]
