"""When a rerun must equal a recording bit for bit, and the rounding tolerance where it cannot.

A recording stores :func:`dlrhit_gym.fingerprint.fingerprint`.  On the same platform (versions, CPU, numpy's
dispatch targets, torch's CPU capability, the kernel-selecting environment variables) a rerun is demanded
bit-identical: the refactor guard.  Elsewhere the kernels round differently in the last bit and the tests
compare within the tolerances below, each with where it comes from.  ``DLRHIT_GYM_STRICT=1`` demands
bit-identical results everywhere: it shows what another platform changes.
"""

from __future__ import annotations

import os

from dlrhit_gym.fingerprint import differences, same_platform

EPS = 2.0**-52  # float64's unit roundoff doubled: one ulp at 1.0
GOLDEN_RTOL = 1e-6
"""Another platform's drift of a golden trajectory, relative to the array's largest magnitude.  The kernels
differ by an ulp (2.2e-16) per operation; the contact stiffness and 25 steps of random actions amplify that
by up to 1e10 (MuJoCo 4.0.1 against 4.1.0, whose 1e-11 differences grew to 1e-3 only in the chaotic
recordings below); what is left is 1e-6 of the scale, 1e5 below a 10 % error."""
CHAOTIC_STAT_RTOL = 1e-2
"""The chaotic recordings' mean and standard deviation per array, relative to the array's largest magnitude,
on another platform: their trajectories part (1e-3 across MuJoCo builds within 25 steps), their statistics
move by the same order, a tenth of a 10 % error."""


def strict(recorded: dict | None, now: dict) -> bool:
    """Whether a rerun on ``now`` must equal the recording made on ``recorded`` bit for bit."""
    return os.environ.get("DLRHIT_GYM_STRICT") == "1" or same_platform(recorded, now)


def platform_note(recorded: dict | None, now: dict) -> str:
    """Where the platforms differ, for a failure message."""
    return "same platform" if same_platform(recorded, now) else f"another platform ({differences(recorded, now)})"
