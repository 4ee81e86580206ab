"""Hand-written baseline policies: one per task, driving the impedance interface from observations only.

They show that the action space means what it says — a desired equilibrium x_d, a stiffness and a
damping ratio go in, and the 5 kHz controller makes the fingertip and the contact force follow.  Each
policy reads only the observation vector (through ``env.observation_layout``) and the env's documented
action mapping (:meth:`~dlrhit_gym.envs.base.DLRHitEnv.target_to_action`, ``stiffness_to_action``, ...);
none reads the simulator's hidden state.  They work in every ``impedance_mode`` and ``target_mode``: in
"fixed" mode the policy's stiffness and damping requests are ignored and the env's fixed ones act.

Reference success rates (agents/README.md)::

    python -m dlrhit_gym.envs.scripted --episodes 50
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

from ..sim.kinematics import L_INV
from ..sim.workspace import solve_ik
from .base import IMPEDANCE_MODES, TARGET_MODES, DLRHitEnv
from .episodes import run_episode


class ScriptedPolicy:
    """Base: turns (x_d, K, ξ) requests of every finger into an action of the env's mode."""

    stiffness = 500.0  # N/m requested in the variable modes
    damping_ratio = 0.7

    def __init__(self, env: gym.Env):
        self.env: DLRHitEnv = env.unwrapped
        if self.env.control != "impedance":
            raise ValueError(f"scripted policies drive control='impedance', not {self.env.control!r}")
        self.layout = self.env.observation_layout
        self.fingers = self.env.fingers
        self.reset()

    def reset(self) -> None:
        """Call at every env reset."""

    @classmethod
    def parameters(cls) -> dict[str, float]:
        """The numeric settings of this controller (class attributes such as ``stiffness``, ``gain``), by name."""
        names = {n for c in cls.__mro__ for n, v in vars(c).items() if type(v) in (int, float) and n[0] != "_"}
        return {n: float(getattr(cls, n)) for n in sorted(names)}

    def configure(self, settings: dict | None) -> ScriptedPolicy:
        """Set the numeric settings ``settings`` (name → number, see :meth:`parameters`) on this controller;
        ValueError naming a setting it lacks, or a value that is not a finite number.  Returns ``self``."""
        accepted = self.parameters()
        for name, value in (settings or {}).items():
            if name not in accepted:
                raise ValueError(f"{type(self).__name__} has no setting {name!r}; it has {sorted(accepted)}")
            kind = type(getattr(type(self), name))  # int settings (step counts) take whole numbers only
            if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value):
                raise ValueError(f"{type(self).__name__} setting {name} must be a finite number, got {value!r}")
            if kind is int and value != int(value):
                raise ValueError(f"{type(self).__name__} setting {name} must be a whole number, got {value!r}")
            setattr(self, name, kind(value))
        return self

    def get(self, obs, name: str) -> np.ndarray:
        return np.asarray(obs[self.layout[name]], float)

    def finger(self, obs, component: str) -> np.ndarray:
        """(n,3) of a per-finger component, e.g. "tip_position"."""
        return np.array([self.get(obs, f"{f}/{component}")[:3] for f in self.fingers])

    def action(self, obs, x_d, stiffness=None, damping_ratio=None) -> np.ndarray:
        env = self.env
        n = env.n
        current = self.finger(obs, "command")  # the commanded x_d (first 3 of the command block)
        parts = [env.target_to_action(np.asarray(x_d, float).reshape(n, 3), current)]
        if env.impedance_mode in ("variable_kp", "variable"):
            k = self.stiffness if stiffness is None else stiffness
            parts.append(np.clip(env.stiffness_to_action(np.broadcast_to(k, (n, 3))), -1, 1))
        if env.impedance_mode == "variable":
            xi = self.damping_ratio if damping_ratio is None else damping_ratio
            parts.append(np.clip(env.damping_to_action(np.broadcast_to(xi, (n, 3))), -1, 1))
        return np.hstack(parts).ravel().astype(np.float32)

    def effective_stiffness(self, obs) -> np.ndarray:
        """The stiffness that acts now (n,3) [N/m], from the observed command block."""
        knorm = np.array([self.get(obs, f"{f}/command")[3:6] for f in self.fingers])
        return self.env.stiffness_from_action(knorm)

    def __call__(self, obs) -> np.ndarray:
        raise NotImplementedError


class FingerReachPolicy(ScriptedPolicy):
    """Put x_d on the goal and correct the small static error from the encoder-based tip estimate."""

    def reset(self):
        self.offset = np.zeros(3)

    def __call__(self, obs):
        goal = self.get(obs, "goal")
        tip = self.finger(obs, "tip_position")[0]
        xd = self.finger(obs, "command")[0]
        if np.linalg.norm(xd - goal - self.offset) < 1e-3:  # arrived: integrate the residual
            self.offset = np.clip(self.offset + 0.5 * (goal - tip), -0.003, 0.003)
        return self.action(obs, (goal + self.offset)[None])


class FingerPressPolicy(ScriptedPolicy):
    """Approach along −n until the sensed force rises, then put x_d F*/K (``touch_depth`` of it) beyond the
    contact point and integrate the sensed normal-force error into x_d."""

    stiffness = 300.0
    approach_step = 0.0015  # m per step toward the wall
    contact_force = 0.3  # N: the sensed normal force that ends the approach
    gain = 0.5  # of the force error per step
    touch_depth = 1.0  # x_d goes this fraction of F*/K beyond the contact point at the touch
    # N/m the surface is assumed to give in series with K (0: rigid, the default): x_d's depth and the force
    # loop's step are then F*·(1/K + 1/k_wall), what two springs in series need (level 3's sprung wall)
    wall_stiffness = 0.0
    anti_windup = 0  # 1: the force loop integrates only once x_d has reached its target (no wind-up while
    # x_d is still rate-limited on its way, as on a soft wall; within 1 mm, so a target outside the x_d box
    # stops the loop); 0: every step (the default)

    def reset(self):
        self.contact = None

    def __call__(self, obs):
        n = self.get(obs, "surface_normal")
        fs = float(self.get(obs, "target_force")[0])
        fn = float(self.get(obs, "normal_force_estimate")[0])
        tip = self.finger(obs, "tip_position")[0]
        xd = self.finger(obs, "command")[0]
        k = float(self.effective_stiffness(obs)[0] @ (n * n))  # K along n of the diagonal stiffness
        if self.contact is None:
            if fn < self.contact_force:
                return self.action(obs, (xd - self.approach_step * n)[None])
            self.contact = tip.copy()
            self.depth = self.touch_depth * fs / self.series(k)
        elif not self.anti_windup or np.linalg.norm(xd - (self.contact - self.depth * n)) < 1e-3:
            self.depth += self.gain * (fs - fn) / self.series(k)
        return self.action(obs, (self.contact - self.depth * n)[None])

    def series(self, k: float) -> float:
        """The stiffness [N/m] the press meets: ``k`` (the finger's K) in series with :attr:`wall_stiffness`."""
        return k if self.wall_stiffness <= 0.0 else 1.0 / (1.0 / k + 1.0 / self.wall_stiffness)


class FingerSlidePolicy(ScriptedPolicy):
    """Touch down, ramp the sensed normal force up to F* through the depth of x_d below the contact, then
    move a reference point from the start to the goal; x_d leads it along the stroke by the friction lag
    μ F*/K (μ = 1 assumed, an upper bound) trimmed by a slowly integrated position error."""

    stiffness = 300.0  # N/m: a stiffer x_d turns each step's jump of x_d into a jolt of the normal force
    damping_ratio = 1.2
    approach_step = 0.001  # m per step down
    contact_force = 0.15  # N
    ramp = 0.5  # N per step while the force builds up
    speed = 0.0008  # m per step of the reference (2 cm/s at 25 Hz) with ξ ≥ 1 ...
    slow_speed = 0.0006  # ... and with less damping (the fixed modes' ξ = 0.7): each x_d step rings more
    gain = 0.4  # of the normal-force error per step
    track_gain = 0.1  # of the along-stroke position error per step
    friction = 1.0  # assumed friction coefficient (the policy is not told the table's)

    def reset(self):
        self.contact = None

    def __call__(self, obs):
        n = self.get(obs, "surface_normal")
        goal = self.get(obs, "goal")
        fs = float(self.get(obs, "target_force")[0])
        fn = float(self.get(obs, "normal_force_estimate")[0])
        tip = self.finger(obs, "tip_position")[0]
        xd = self.finger(obs, "command")[0]
        k = self.effective_stiffness(obs)[0]
        kn = float(k @ (n * n))
        if self.contact is None:
            if fn < self.contact_force:
                return self.action(obs, (xd - self.approach_step * n)[None])
            self.contact = tip.copy()
            self.depth = fn / kn
            self.ref = tip - (tip @ n) * n
            self.trim = 0.0
            self.ramping = True
        if self.ramping:
            self.depth += min(self.ramp, fs - fn) / kn if fn < fs else 0.0
            self.ramping = fn < fs - 0.1
        else:
            self.depth += self.gain * (fs - fn) / kn
        plane = goal - (goal @ n) * n
        tip_plane = tip - (tip @ n) * n
        u = plane - self.ref
        dist = np.linalg.norm(u)
        xi = float(self.get(obs, f"{self.fingers[0]}/command")[6:9].min())
        speed = self.speed if xi >= 1.0 else self.slow_speed
        if not self.ramping and dist > 1e-9:
            self.ref = self.ref + u * min(1.0, speed / dist)
        stroke = plane - self.contact + (self.contact @ n) * n
        u = stroke / max(np.linalg.norm(stroke), 1e-9)
        kt = float(k @ (u * u))
        if not self.ramping:
            self.trim = float(np.clip(self.trim + self.track_gain * (self.ref - tip_plane) @ u, -0.005, 0.005))
        lead = (self.friction * fs / kt + self.trim) * u if not self.ramping else 0.0
        x = self.ref + lead + ((self.contact @ n) - self.depth) * n
        return self.action(obs, x[None])


class HandReachPolicy(ScriptedPolicy):
    """Inverse kinematics of each finger's goal (the robot's own kinematic model), then x_d along the forward
    kinematics of a straight line in joint space — a straight Cartesian path would drag the thumb through
    the other fingers."""

    move_steps = 20  # steps of the joint-space interpolation (0.8 s at 25 Hz)

    def reset(self):
        self.plan = None
        self.k = 0

    def get(self, obs, name):
        return np.asarray(obs["observation"][self.layout[name]], float)

    def __call__(self, obs):
        env = self.env
        goal = np.asarray(obs["desired_goal"], float).reshape(-1, 3)
        if self.plan is None:
            q0 = np.clip(self.finger(obs, "motor_position") @ L_INV.T, env.q_lo, env.q_hi)
            q1 = np.array([solve_ik(env.hand, f, goal[f], q0[f])[0] for f in range(env.n)])
            self.plan = (q0, q1)
        self.k += 1
        s = min(1.0, self.k / self.move_steps)
        q0, q1 = self.plan
        x_d = goal if s >= 1.0 else env.tips_at(q0 + s * (q1 - q0))
        return self.action(obs, x_d)


class HandGraspPolicy(ScriptedPolicy):
    """Pinch across world y between the index finger (+y side) and the ring finger (−y side): move above
    the object's flanks, descend to the grasp height, close until each finger senses the contact, squeeze
    to a grip force by integrating the sensed force error, then lift 8 mm and hold.  Thumb, middle and
    little finger keep their open posture, unless ``top_press`` > 0: then the middle finger is lowered onto
    the object's top once the pinch closes and presses down with that force, integrated the same way
    (the level table's search: 4 N of grip and 1.5 N on top at level 2)."""

    stiffness = 400.0
    grip = 2.0  # N per finger
    clearance = 0.008  # m between fingertip and object flank before closing
    close_step = 0.0015  # m per step while closing ...
    touch_step = 0.0005  # ... and within 3 mm of where a (possibly turned) box's corner may be
    contact_force = 0.3  # N sensed, ends the closing
    gain = 0.3
    lift = 0.008  # m
    pair = (("index", 1.0), ("ring", -1.0))
    top_press = 0.0  # N the middle finger presses down on the object's top (0: it keeps its open posture)
    top_step = 0.0005  # m per step the middle finger's x_d descends until it senses the top

    def reset(self):
        self.phase = "approach"
        self.depth = {}
        self.lifted = 0.0
        self.top_z = None  # the middle finger's x_d height once it descends onto the top
        self.top_depth = None  # its integrated press, once it senses the top

    def __call__(self, obs):
        env = self.env
        start = self.get(obs, "object_start")
        half = self.get(obs, "object_size")
        kind = int(np.argmax(self.get(obs, "object_type")))
        xd = self.finger(obs, "command")
        tips = self.finger(obs, "tip_position")
        force = self.finger(obs, "tip_force")
        target = xd.copy()
        # the task's grasp height: 0.3 r below a sphere's equator, 12 mm below the top of a cylinder or box
        z_grip = start[2] - 0.3 * half[0] if kind == 0 else start[2] + half[2] - env.grip_below_top
        x_pad = start[0] - env.hand.params.geometry.tip_radius  # the pad faces −x: capsule axis over the centre
        flank = half[1] + env.hand.params.geometry.tip_radius
        near = (np.hypot(half[0], half[1]) if kind == 2 else half[1]) + env.hand.params.geometry.tip_radius + 0.003
        idx = {f: self.fingers.index(f) for f, _ in self.pair}
        if self.phase == "approach":
            for f, s in self.pair:
                target[idx[f]] = (x_pad, start[1] + s * (flank + self.clearance), z_grip + 0.03)
            if all(np.linalg.norm(tips[idx[f]] - target[idx[f]]) < 0.003 for f, _ in self.pair):
                self.phase = "descend"
        elif self.phase == "descend":
            for f, s in self.pair:
                target[idx[f]] = (x_pad, start[1] + s * (flank + self.clearance), z_grip)
            if all(abs(tips[idx[f], 2] - z_grip) < 0.002 for f, _ in self.pair):
                self.phase = "close"
                self.y = {f: start[1] + s * (flank + self.clearance) for f, s in self.pair}
        else:
            for f, s in self.pair:
                sensed = s * force[idx[f], 1]
                if f not in self.depth:
                    if sensed < self.contact_force:
                        slow = s * (self.y[f] - start[1]) < near
                        self.y[f] -= s * (self.touch_step if slow else self.close_step)
                    else:
                        self.depth[f] = 0.0
                else:
                    self.depth[f] = self._pressed(self.depth[f], self.grip, sensed)
                y = self.y[f] - s * self.depth.get(f, 0.0)
                target[idx[f]] = (x_pad, y, z_grip + self.lifted)
            if len(self.depth) == len(self.pair):
                self.lifted = min(self.lift, self.lifted + 0.001)
        if self.top_press > 0:
            top = start[2] + (half[0] if kind == 0 else half[2])
            target[self.fingers.index("middle")] = self._top_target(start, top, tips, force)
        return self.action(obs, target)

    def _pressed(self, depth: float, goal: float, sensed: float) -> float:
        """A fingertip's x_d depth past its contact after one step of integral action on the sensed force
        error (``goal`` − ``sensed`` [N]), kept within [−5, 20] mm."""
        return min(max(depth + self.gain * (goal - sensed) / self.stiffness, -0.005), 0.02)

    def _top_target(self, start, top, tips, force) -> tuple[float, float, float]:
        """The middle finger's x_d: above the top (the pad point 6 mm over it, one fingertip radius toward
        +x), then down by ``top_step`` per step until it senses the top, then pressing with ``top_press``."""
        m = self.fingers.index("middle")
        r = self.env.hand.params.geometry.tip_radius
        x, above = start[0] + r, top + r + 0.006
        sensed = force[m, 2]  # the top pushes the fingertip up
        if self.top_z is None:
            if self.phase == "approach" or abs(tips[m, 2] - above) > 0.002:
                return x, start[1], above
            self.top_z = above
        if self.top_depth is None:
            if sensed < self.contact_force:
                self.top_z -= self.top_step
            else:
                self.top_depth = 0.0
        else:
            self.top_depth = self._pressed(self.top_depth, self.top_press, sensed)
        return x, start[1], self.top_z - (self.top_depth or 0.0) + self.lifted


class HandTurnPolicy(ScriptedPolicy):
    """Finger gaiting on the roller's rim, the fingers taking turns in ``drivers`` order.

    A finger presses at ``front`` radians ahead of the roller's top (toward world +x), along the radius.  The
    driver then drags the rim toward the palm: x_d leads its fingertip by ``lead`` along the rim and
    lies ``grip``/K inside it (both from the fingertip's place now: the pad rolls on the rim, so a fixed
    path would press ever harder), until the fingertip is ``back`` radians from the top or the roller's
    encoder reads the target; the lead shrinks to ``min_lead`` over the last ``slow_angle``.  The driver then
    holds still (x_d half the lead ahead: all of it would push on, none would let it spring back),
    the next finger (waiting above the front) presses there — a finger resting on the rim while the roller
    turns would brake it — and the driver lifts and returns over the top while the next one drags."""

    stiffness = 400.0
    grip = 1.5  # N pressed into the rim, along its radius
    lead = 0.006  # m along the rim that x_d leads the dragging fingertip by (K · lead must beat the finger's
    # own friction at rest: 2.6 mm, 1 N at 400 N/m, leaves it stuck)
    front = 0.6  # rad ahead of the top where a stroke starts ...
    back = -0.1  # ... and behind it where it ends
    min_lead = 0.004  # m: the lead shrinks to this over the last ``slow_angle``
    slow_angle = 0.35  # rad before the target the lead starts shrinking
    stop_angle = 0.03  # rad before the target the drag stops
    press_step = 0.0015  # m per step down onto the rim
    return_step = 0.2  # rad per step over the top on the way back
    contact_force = 0.3  # N sensed, ends the press
    clearance = 0.01  # m above the rim while waiting and returning
    drivers = ("index", "middle", "ring")

    def reset(self):
        self.phase = {f: "press" if k == 0 else "wait" for k, f in enumerate(self.drivers)}
        self.active = 0
        self.hold = {}  # x_d (polar: rim angle, distance from the axis) of a finger holding still
        self.back_at = {}  # rim angle of a returning finger's x_d

    def __call__(self, obs):
        env = self.env
        r = float(self.get(obs, "roller_radius")[0])
        left = float(self.get(obs, "target_angle")[0] - self.get(obs, "roller_angle")[0])
        centre = np.array(env.hand.params.roller.centre, float)
        centre[2] = env.top_height - r
        xd = self.finger(obs, "command")
        tips = self.finger(obs, "tip_position")
        force = self.finger(obs, "tip_force")
        target = xd.copy()
        driver, following = self.drivers[self.active], self.drivers[(self.active + 1) % len(self.drivers)]
        depth = self.grip / self.stiffness

        def polar(p):  # (rim angle from the top, + toward world +x; distance from the axis)
            rel = p[[0, 2]] - centre[[0, 2]]
            return float(np.arctan2(rel[0], rel[1])), float(np.linalg.norm(rel))

        def at(alpha, radius, y):
            return (centre[0] + radius * np.sin(alpha), y, centre[2] + radius * np.cos(alpha))

        for f in self.drivers:
            i = self.fingers.index(f)
            phase, y = self.phase[f], tips[i, 1]
            alpha, rho = polar(tips[i])
            if phase == "wait":
                target[i] = at(self.front, r + self.clearance, y)
                ready = np.linalg.norm(tips[i] - target[i]) < 0.004
                if f == following and self.phase[driver] == "hold" and ready:
                    self.phase[f] = "press"
            elif phase == "press":  # along the radius at the front
                target[i] = at(self.front, min(polar(xd[i])[1], r + self.clearance) - self.press_step, y)
                if np.linalg.norm(force[i]) > self.contact_force:
                    self.hold[f] = (alpha, rho - depth)
                    self.phase[f] = "drag" if f == driver else "hold"
            elif phase == "drag":
                lead = max(self.min_lead, self.lead * min(1.0, max(left, 0.0) / self.slow_angle)) / rho
                target[i] = at(alpha - lead, rho - depth, y)
                if alpha <= self.back or left <= self.stop_angle:  # half the lead: the finger stays (its friction)
                    self.hold[f] = (alpha - lead / 2, rho - depth)  # and does not spring back with the roller
                    self.phase[f] = "hold"
            elif phase == "hold":
                target[i] = at(*self.hold[f], y)
            else:  # "return": out along the radius, then over the top to the front
                if rho < r + 1.5 * self.clearance:
                    target[i] = at(self.back_at[f], r + 2 * self.clearance, y)
                else:
                    self.back_at[f] = min(self.front, self.back_at[f] + self.return_step)
                    target[i] = at(self.back_at[f], r + 2 * self.clearance, y)
                    if self.back_at[f] >= self.front:
                        self.phase[f] = "wait"
        if self.phase[driver] == "hold" and self.phase[following] == "hold" and left > self.stop_angle:
            self.phase[driver], self.phase[following] = "return", "drag"
            self.back_at[driver] = self.hold[driver][0]
            self.active = (self.active + 1) % len(self.drivers)
        if env.target_mode == "absolute":  # x_d as far per step as "delta" moves it: a jump would strike the rim
            target = xd + np.clip(target - xd, -env.max_target_step, env.max_target_step)
        return self.action(obs, target)


POLICIES: dict[str, type[ScriptedPolicy]] = {
    "DLRHit/FingerReach-v0": FingerReachPolicy,
    "DLRHit/FingerPress-v0": FingerPressPolicy,
    "DLRHit/FingerSlide-v0": FingerSlidePolicy,
    "DLRHit/HandReach-v0": HandReachPolicy,
    "DLRHit/HandReachDense-v0": HandReachPolicy,
    "DLRHit/HandGrasp-v0": HandGraspPolicy,
    "DLRHit/HandTurn-v0": HandTurnPolicy,
}


def scripted_policy(env: gym.Env) -> ScriptedPolicy:
    """The scripted policy of an env made by ``gym.make`` (looked up by its id, else by its task class);
    call its ``reset()`` after every ``env.reset()``."""
    unwrapped = env.unwrapped
    spec = getattr(unwrapped, "spec", None)
    if spec is not None and spec.id in POLICIES:
        return POLICIES[spec.id](env)
    for env_id, policy in POLICIES.items():
        if type(unwrapped).__name__ == gym.spec(env_id).entry_point.split(":")[1]:
            return policy(env)
    raise ValueError(f"no scripted policy for {type(unwrapped).__name__}; known: {tuple(POLICIES)}")


def evaluate(env_id: str, episodes: int = 50, seed: int = 0, **make_kwargs) -> dict:
    """Run the scripted policy of ``env_id`` for ``episodes`` episodes (seeds seed, seed+1, ...)."""
    env = gym.make(env_id, **make_kwargs)
    policy = scripted_policy(env)
    t0 = time.perf_counter()
    runs = [run_episode(env, policy, seed + ep) for ep in range(episodes)]
    wall = time.perf_counter() - t0
    env.close()
    successes, returns, steps = [ep.success for ep in runs], [ep.total_reward for ep in runs], sum(map(len, runs))
    return {
        "env_id": env_id,
        "episodes": episodes,
        "success_rate": float(np.mean(successes)),
        "mean_return": float(np.mean(returns)),
        "steps_per_s": steps / wall,
        "successes": successes,
    }


def main(argv: list[str] | None = None) -> list[dict]:
    ap = argparse.ArgumentParser(description="Success rates of the scripted baselines (a Markdown table)")
    ap.add_argument("--episodes", type=int, default=50)
    ap.add_argument("--seed", type=int, default=0, help="episode k uses seed + k")
    ap.add_argument("--env", action="append", help="env id (repeatable); default: every task")
    ap.add_argument("--impedance-mode", action="append", choices=IMPEDANCE_MODES, help="repeatable; default: all three")
    ap.add_argument("--target-mode", default="delta", choices=TARGET_MODES)
    args = ap.parse_args(argv)
    ids = args.env or list(POLICIES)
    modes = args.impedance_mode or list(IMPEDANCE_MODES)
    rows = []
    print(f"| {'env id':<26} | impedance_mode | target_mode | episodes | success | mean return | env steps/s |")
    print(f"|{'-' * 28}|----------------|-------------|----------|---------|-------------|-------------|")
    for env_id in ids:
        for mode in modes:
            r = evaluate(env_id, args.episodes, args.seed, impedance_mode=mode, target_mode=args.target_mode)
            rows.append({**r, "impedance_mode": mode, "target_mode": args.target_mode})
            print(
                f"| {env_id:<26} | {mode:<14} | {args.target_mode:<11} | {r['episodes']:>8} | "
                f"{100 * r['success_rate']:6.0f}% | {r['mean_return']:11.2f} | {r['steps_per_s']:11.0f} |",
                flush=True,
            )
    return rows


if __name__ == "__main__":
    main()
