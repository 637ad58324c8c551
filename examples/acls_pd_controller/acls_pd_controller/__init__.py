"""acls_pd_controller: an outside controller kind for acls, registered through the `acls.controllers` entry point.

`KIND` is all acls loads when it reads its registry (data only); the core and its settings are in `core`,
imported when the kind flies. With this package installed, `controller.kind: pd` flies it in scenarios,
`--controller pd` in the launcher, `{controller.kind: pd}` in a campaign, and the reports label it "PD".

`GATED` ('pd_gated', e.g. "lqti+pd_gated") is a final-phase kind that may have no command: it has a status
topic of its own, which the generic controller node publishes each step before the command.
"""
from acls_graph.controllers import ControllerKind
from acls_graph.topics import controller_status

KIND = ControllerKind(
    name="pd",
    label="PD",
    core="acls_pd_controller.core:make",
    settings="acls_pd_controller.core:SETTINGS",
    phases=("approach", "final"),     # it flies the whole landing
    inputs=("guidance",),             # it reads the guidance's answer to the same step
    config="acls_pd_controller:pd.yaml",   # its params file, shipped in this package
)

GATED = ControllerKind(
    name="pd_gated",
    label="PD gated",
    core="acls_pd_controller.core:make_gated",
    settings="acls_pd_controller.core:GATED_SETTINGS",
    phases=("final",),                      # the approach kind flies before it, and each step it declines
    inputs=("guidance",),
    status_topic=controller_status("pd_gated"),   # /acls/pd_gated/status: whether a command follows
)
