"""loiterpath: the shortest flyable path for a fixed-wing UAV to a loiter over a ground sensor.

Pipeline (data flows one way): pose -> path (:mod:`loiterpath.dubins`) -> waypoints and mission
(:mod:`loiterpath.mission`) -> files (:mod:`loiterpath.files`) or vehicle (:mod:`loiterpath.link`,
:mod:`loiterpath.sim`) -> track -> report (:mod:`loiterpath.check`).
"""

__version__ = "0.1.0"
