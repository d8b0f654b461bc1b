"""`companion sil`: the whole software-in-the-loop stack in one command.

Trains a policy first when none is given (cached by the mission's sha256), then starts, each as
a separate process in its own process group with matching ports and Zenoh endpoints:

    mosquitto (when installed)      MQTT broker on a free port
    rf-world serve MISSION          listens on Zenoh tcp/127.0.0.1:Z
    fake-autopilot MISSION          connects to Z; MAVLink udpout to 127.0.0.1:L
    companion fly --policy Q        connects to Z; MAVLink udpin on L; MQTT to the broker

It follows the ground-truth pose on Zenoh (to count wall penetrations independently of the
autopilot), shows the search's progress from the companion's flight log, prints a summary table
and stops every process it started on success, failure or Ctrl-C (SIGTERM to the group, then
SIGKILL). Exit status: the companion's (0 found, 1 not found or failed), 2 bad input.

Modules: `command` (arguments and the run), `stack` (the child processes and their ports),
`watch` (ground truth and progress), `summary` (the table and the JSON figures),
`policy_cache` (the policy to fly).
"""

from companion.sil.command import configure, run
from companion.sil.policy_cache import policy_for
from companion.sil.stack import Child, Stack
from companion.sil.watch import PoseWatcher, wall_penetrations

__all__ = ["Child", "PoseWatcher", "Stack", "configure", "policy_for", "run",
           "wall_penetrations"]
