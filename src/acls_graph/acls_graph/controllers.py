"""The registry of controller kinds: the one table saying which controllers exist and how each is wired.

A `ControllerKind` says, for one kind: its label, the phases it can fly
(approach, final), its core (a factory, loaded only when flown) and its
settings, the senders whose answers to the same step it needs ("whose answer
needs whose", `inputs`), whether it reads the deck and the ramp, the topics it answers on
and the fault kinds a scenario may inject into its output. The scenario's
`controller.kind`, the fault targets, the supervisor, the runner, the step
answers, the launcher, the recorder, the report and the campaign all read it
here; nothing else lists the controllers.

A scenario's controller is its phases, written as the approach kind, or
"approach+final" when the final phase has a kind of its own (the paper's
"lqti+mpc": the LQTI flies the approach, the MPC the final phase; "lqti": the
LQTI flies both). The approach kind is also the final phase's fallback: a final
step without a command is flown by it.

Outside packages add kinds through the entry point group `acls.controllers`
(`ENTRY_POINT_GROUP`): each entry point names a `ControllerKind`. Only data is
loaded with the registry (cores and settings are "module:attribute" strings),
so registering imports nothing of acls but this module. ROS-free.
"""
from __future__ import annotations

import functools
import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from importlib.metadata import entry_points
from typing import Any

from .causes import INJECTED_SOLVER_FAIL
from .spec import SpecError
from .topics import CONTROLLER_TOPICS, MPC_DIAGNOSTICS, RUN_TOPICS, Topic, controller_command

ENTRY_POINT_GROUP = "acls.controllers"
PHASES = ("approach", "final")
COMMON_FAULT_KINDS = ("silent", "nan", "frozen", "bias", "noise", "delay")
# senders that are not controllers, and whose answers they need: the guidance reads the deck prediction
GUIDANCE_INPUTS = ("prediction",)


def load(reference: str) -> Any:
    """The object a "module:attribute" reference names."""
    module, _, attribute = reference.partition(":")
    return getattr(importlib.import_module(module), attribute)


@dataclass(frozen=True)
class ControllerKind:
    name: str                            # in scenarios, campaigns, topics, fault targets and reports
    label: str                           # in reports and figures
    core: str                            # "module:factory"; factory(scenario, model, params) -> core
    settings: str                        # "module:attribute": its tuple of `Setting` (node parameters)
    phases: tuple[str, ...] = PHASES     # which phases it can fly
    inputs: tuple[str, ...] = ("guidance",)    # senders whose answer to the same step it needs
    reads_deck: bool = False             # reads the deck (its state, or its prediction on a predicted deck)
    # reads the ramp's forecast (the true one on an oracle deck, its own prediction channel on a predicted one)
    # on a ship, when the scenario's controller.ramp_guard is on
    reads_ramp: bool = False
    fault_kinds: tuple[str, ...] = COMMON_FAULT_KINDS
    # where it says that a step has no command and why (then its liveliness is judged there); None: it always
    # answers a command
    status_topic: Topic | None = None
    # "module:function" wording the status text of a step without a command in a cause (the MPC: its solver's
    # "OSQP status ..."); None: the text as the kind gives it
    status_words: str | None = None
    node: str = "acls_control.nodes.controller_node:ControllerNode"     # its node class (the generic host)
    # its params file: a file of acls_bringup's config/ (a built-in kind), or "package:file" for one shipped in an
    # installed Python package (an outside kind's own); None: the settings' defaults
    config: str | None = None

    @property
    def command_topic(self) -> Topic:
        return controller_command(self.name, judged=self.status_topic is None)

    @property
    def topics(self) -> tuple[Topic, ...]:
        return (self.command_topic, *(() if self.status_topic is None else (self.status_topic,)))

    @property
    def judged_on(self) -> Topic:
        """The answer its liveliness is judged by."""
        return self.status_topic or self.command_topic

    def worded_status(self, status_text: str) -> str:
        """Its status text as a cause gives it (`causes.not_solved`); an injected failure's is the injection's."""
        if self.status_words is None or status_text == INJECTED_SOLVER_FAIL:
            return status_text
        return str(load(self.status_words)(status_text))

    def load_settings(self) -> tuple:
        return tuple(load(self.settings))

    def load_core(self) -> Callable:
        return load(self.core)


BUILT_IN = (
    ControllerKind("lqti", "LQTI", "acls_control.controllers:lqti_core", "acls_control.controllers:LQTI_SETTINGS",
                   node="acls_control.nodes.lqti_node:LqtiNode", config="lqti.yaml"),
    ControllerKind("mpc", "MPC", "acls_control.controllers:mpc_core", "acls_control.controllers:MPC_SETTINGS",
                   phases=("final",), inputs=("guidance", "prediction"), reads_deck=True, reads_ramp=True,
                   fault_kinds=(*COMMON_FAULT_KINDS, "solver_fail"), status_topic=MPC_DIAGNOSTICS,
                   status_words="acls_control.qp_solver:status_words",
                   node="acls_control.nodes.mpc_node:MpcNode", config="mpc.yaml"),
    # the field's baseline (glide-path PI, flight-path and pitch loops, APC, deck motion compensation)
    ControllerKind("acls", "ACLS", "acls_control.controllers:acls_core", "acls_control.acls_baseline:ACLS_SETTINGS",
                   inputs=("guidance", "prediction"), reads_deck=True, config="acls.yaml"),
)
# how the reports have always called the paper's two controllers
LABELS = {"lqti": "LQTI only", "lqti+mpc": "LQTI+MPC"}


@functools.cache
def kinds() -> dict[str, ControllerKind]:
    """Every registered kind by name: the built-in ones, then the entry points' (a clash is an error)."""
    table = {k.name: k for k in BUILT_IN}
    for point in sorted(entry_points(group=ENTRY_POINT_GROUP), key=lambda p: p.name):
        kind = point.load()
        if not isinstance(kind, ControllerKind):
            raise TypeError(f"entry point {point.name!r} ({point.value}) in {ENTRY_POINT_GROUP}: expected a "
                            f"ControllerKind, got {type(kind).__name__}")
        if kind.name in table or "+" in kind.name or kind.name != point.name:
            raise ValueError(f"entry point {point.name!r} in {ENTRY_POINT_GROUP}: kind {kind.name!r} must be "
                             "named as its entry point, without '+', and not clash with " + ", ".join(table))
        table[kind.name] = kind
    return table


def kind(name: str) -> ControllerKind:
    return kinds()[name]


@dataclass(frozen=True)
class Phases:
    """A scenario's controller: who flies the approach and who the final phase."""

    approach: str
    final: str

    @property
    def name(self) -> str:
        return self.approach if self.final == self.approach else f"{self.approach}+{self.final}"

    @property
    def kinds(self) -> tuple[str, ...]:
        """The kinds that fly, approach first (once each)."""
        return tuple(dict.fromkeys((self.approach, self.final)))

    @property
    def has_final_kind(self) -> bool:
        return self.final != self.approach


def phases(name: str, field: str = "controller.kind") -> Phases:
    """The phases of a controller name ("lqti", "lqti+mpc", ...); SpecError naming the field and what is allowed."""
    if isinstance(name, list | tuple):
        name = "+".join(map(str, name))
    if not isinstance(name, str):
        raise SpecError(field, f"got {name!r}; allowed: {allowed()}")
    parts = name.split("+")
    if len(parts) > len(PHASES):
        raise SpecError(field, f"got {name!r}; allowed: {allowed()} (two phases at most)")
    table = kinds()
    for phase, part in zip(PHASES, parts + [parts[0]] * (len(PHASES) - len(parts)), strict=True):
        if part not in table:
            raise SpecError(field, f"got {name!r}; allowed: {allowed()} (no controller kind {part!r})")
        if phase not in table[part].phases:
            raise SpecError(field, f"got {name!r}; allowed: {allowed()} ({part!r} cannot fly the {phase} phase; "
                                   f"it flies: {', '.join(table[part].phases)})")
    return Phases(parts[0], parts[-1])


def allowed() -> str:
    """What a controller name may be, for errors."""
    return ("one of " + ", ".join(repr(n) for n in names())
            + " (the kind of both phases, or 'approach+final')")


def names() -> tuple[str, ...]:
    """The controller names a run can be given: each kind flying both phases alone, and with each final kind."""
    table = kinds()
    both = [n for n, k in table.items() if set(PHASES) <= set(k.phases)]
    finals = [n for n, k in table.items() if "final" in k.phases and not set(PHASES) <= set(k.phases)]
    return (*both, *(f"{a}+{f}" for a in both for f in finals))


def label(name: str) -> str:
    """A controller name as reports show it."""
    if name in LABELS:
        return LABELS[name]
    try:
        p = phases(name)
    except SpecError:
        return name
    return "+".join(kind(k).label for k in p.kinds)


# ------------------------------------------------------------------ whose answer needs whose

def step_inputs(p: Phases, predicted: bool) -> dict[str, tuple[str, ...]]:
    """Sender -> the senders whose answers to the same step it needs, for a run of these phases: the guidance
    and each flying kind's inputs, among the senders the run has (a deck prediction only on a predicted deck)."""
    present = {"guidance", *p.kinds, *(("prediction",) if predicted else ())}
    table = {"guidance": GUIDANCE_INPUTS, **{k: kind(k).inputs for k in p.kinds}}
    return {s: tuple(i for i in needs if i in present) for s, needs in table.items()}


def senders(p: Phases, predicted: bool) -> tuple[str, ...]:
    """Every sender a step may hear from, in the order their causes are worded."""
    return (*(("prediction",) if predicted else ()), "guidance", *p.kinds)


def fault_targets() -> dict[str, tuple[str, ...]]:
    """Fault target -> the kinds it accepts: the guidance, every controller kind, the deck measurement."""
    return {"guidance": COMMON_FAULT_KINDS, **{n: k.fault_kinds for n, k in kinds().items()},
            "deck_measurement": ("nan", "frozen", "bias", "noise", "dropout")}


def fault_inputs() -> dict[str, tuple[str, ...]]:
    """Sender -> its inputs among the fault targets: a sender whose input is silent by injection is silent too."""
    targets = fault_targets()
    return {n: tuple(i for i in k.inputs if i in targets) for n, k in kinds().items()}


def cause_of(sender: str, inputs: Mapping[str, tuple[str, ...]], own: Callable[[str], str | None]) -> str | None:
    """Why `sender`'s answer to a step is missing: its own cause (`own`: lost, silent, rejected ...), else the
    first of its inputs' causes ("without its input (...)"); None: nothing is missing. The runner and the
    supervisor node's `StepAnswers` word every step's causes with this one function."""
    from .causes import without

    cause = own(sender)
    if cause is not None:
        return cause
    for source in inputs.get(sender, ()):
        cause = cause_of(source, inputs, own)
        if cause is not None:
            return without(source, cause)
    return None


def run_topics() -> tuple[Topic, ...]:
    """What a run's recording holds: the topic table's run topics and every registered kind's answers."""
    known = {t.name for t in RUN_TOPICS}
    extra = {t.name: t for k in kinds().values() for t in k.topics if t.name not in known}
    return (*RUN_TOPICS, *extra.values())


def answer_topics() -> tuple[Topic, ...]:
    """The controllers' answers to the states (a recording ends them at the result's step): the topic table's
    and every registered kind's."""
    known = {t.name for t in CONTROLLER_TOPICS}
    extra = {t.name: t for k in kinds().values() for t in k.topics if t.name not in known}
    return (*CONTROLLER_TOPICS, *extra.values())
