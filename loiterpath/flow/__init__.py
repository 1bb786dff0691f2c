"""The ground-station flow of :func:`loiterpath.fly.fly_to_sensor`, one step per module.

observe (:mod:`.observe`: fresh state, vehicle clock, the autopilot's wind) -> model the link
(:mod:`.linkmodel`) -> choose the hand-over moment and the pose there (:mod:`.moment`) -> plan
(:func:`loiterpath.mission.make_plan`) and reject a plan the state cannot justify (:mod:`.sanity`)
-> hand over: upload and verify while the aircraft flies on undisturbed, switch at the moment
(:mod:`.handover`) -> follow until the loiter is captured (:mod:`.follow`) -> check
(:mod:`loiterpath.check`). Each step takes and returns small frozen values, so each is testable alone.
The timing model is derived in ``docs/handover.md``.
"""
