"""A ~1 s handling trial for sweep and fault tests (about 0.3 s of CPU on paper-nominal).

One 1 s lift of 0.1 m from the pick pose, 0.1 s rests, a 0.1 s settle: the overrides of
:data:`SHORT`.
"""

PICK = [0.85, 0.0, 0.8, 0.0, 0.0, 0.0]
SHORT = {
    "task.waypoints": [PICK, [0.85, 0.0, 0.9, 0.0, 0.0, 0.0]],
    "task.segment_duration_s": [1.0],
    "task.dwell_s": [0.1, 0.1],
    "timing.settle_s": 0.1,
}
