"""acls_pd_controller: an outside controller kind for acls, registered through the `acls.controllers` entry point.

`KIND` is all acls loads when it reads its registry (data only); the core and its settings are in `core`,
imported when the kind flies. With this package installed, `controller.kind: pd` flies it in scenarios,
`--controller pd` in the launcher, `{controller.kind: pd}` in a campaign, and the reports label it "PD".
"""
from acls_graph.controllers import ControllerKind

KIND = ControllerKind(
    name="pd",
    label="PD",
    core="acls_pd_controller.core:make",
    settings="acls_pd_controller.core:SETTINGS",
    phases=("approach", "final"),     # it flies the whole landing
    inputs=("guidance",),             # it reads the guidance's answer to the same step
    config="acls_pd_controller:pd.yaml",   # its params file, shipped in this package
)
