"""Suite-wide set-up, run before any test module is imported."""

import os

# pymavlink's mavutil picks its dialect's wire version when it is first imported: MAVLink 2, as
# the vehicle speaks, whichever test module happens to import it first.
os.environ.setdefault("MAVLINK20", "1")
