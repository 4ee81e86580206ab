"""The plant: generated MJCF, elastic differential transmission (1)–(6), distal coupling, finger subsets."""

from __future__ import annotations

from importlib import resources

import mujoco
import numpy as np
import pytest

from dlrhit_gym import Hand
from dlrhit_gym.sim.mjcf import generated_files
from dlrhit_gym.sim.model import HandIndex, load_model, validate_fingers
from dlrhit_gym.sim.params import COUPLING, FINGERS, HandParams


def test_shipped_assets_match_the_parameters():
    """assets/ is generated from params.py: the shipped files must be what the generator writes now."""
    for name, text in generated_files().items():
        shipped = (resources.files("dlrhit_gym.assets") / name).read_text()
        assert shipped == text, f"assets/{name} is stale: run `python -m dlrhit_gym.sim.mjcf`"


def test_joint_limits_are_radians_from_the_dh_sheet():
    p = HandParams()
    m = load_model("free", FINGERS, p)
    for f in FINGERS:
        np.testing.assert_allclose(m.joint(f"{f}_flexion").range, p.geometry.flexion_range)
        np.testing.assert_allclose(m.joint(f"{f}_middle").range, p.geometry.middle_range)
        assert m.joint(f"{f}_flexion").range[1] == pytest.approx(np.deg2rad(85.0))


def test_finger_subset_builds_a_smaller_model():
    full = load_model("free", FINGERS, HandParams())
    one = load_model("free", ("index",), HandParams())
    assert one.nv == full.nv // 5 and one.ntendon == 3 and one.nu == 3 and one.neq == 1
    with pytest.raises(ValueError, match="fingers"):
        validate_fingers(("index", "pinky"))
    with pytest.raises(ValueError, match="fingers"):
        validate_fingers(())


def test_coupling_matrix_both_ways_and_power():
    """θ = L q (1) and τ_joint = Lᵀ τ_motor (2): the transmission neither makes nor loses power."""
    rng = np.random.default_rng(0)
    q_dot, tau_m = rng.normal(size=3), rng.normal(size=3)
    theta_dot = COUPLING @ q_dot
    assert theta_dot @ tau_m == pytest.approx(q_dot @ (COUPLING.T @ tau_m))
    np.testing.assert_allclose(np.linalg.solve(COUPLING, theta_dot), q_dot)
    # middle motor drives the middle joint alone; the bevel pair: flexion = mean, abduction = half difference
    q = np.linalg.solve(COUPLING, [0.0, 0.2, 0.4])
    np.testing.assert_allclose(q, [0.1, 0.3, 0.0])


def test_spring_torque_on_both_sides():
    """τ = K (θ − L q) (6): the tendon spring pulls the motor by −τ and drives the links by Lᵀ τ."""
    p = HandParams()
    m = load_model("free", ("index",), p)
    d = mujoco.MjData(m)
    ix = HandIndex.build(m, ("index",))
    q3 = np.array([0.05, 0.6, 0.4])
    theta = COUPLING @ q3 + np.array([0.01, -0.02, 0.015])
    d.qpos[ix.link_qpos[0]] = [*q3, q3[2]]
    d.qpos[ix.motor_qpos[0]] = theta
    mujoco.mj_forward(m, d)
    tau = np.asarray(p.drive.stiffness) * (theta - COUPLING @ q3)
    np.testing.assert_allclose(d.qfrc_passive[ix.motor_dof[0]], -tau, rtol=1e-12)
    link = d.qfrc_passive[ix.link_dof[0]]
    np.testing.assert_allclose([link[0], link[1], link[2] + link[3]], COUPLING.T @ tau, rtol=1e-12)
    # the tendon length sensor reads the spring deflection L q − θ
    np.testing.assert_allclose(d.sensor("index_deflection_a").data, (COUPLING @ q3 - theta)[1])


def test_distal_follows_middle_during_motion():
    hand = Hand(fingers=("index",), seed=0, perfect_sensors=True)
    mid0 = hand.joint_positions()[0, 2]
    hand.set_target(hand.target + [[0.0, 0.0, -0.02]], stiffness=[[800.0] * 3])
    worst = 0.0
    for _ in range(40):
        hand.run(0.01)
        q = hand.joint_positions()[0]
        worst = max(worst, abs(q[3] - q[2]))
    travel = abs(hand.joint_positions()[0, 2] - mid0)
    assert travel > 0.05  # the middle joint really moved
    assert worst < 0.01 * travel  # the 1:1 coupling holds to within 1 % of the motion


def test_reset_is_a_rest_state():
    """Reset puts the springs in static equilibrium with gravity: nothing moves by more than µm."""
    hand = Hand(seed=0, perfect_sensors=True)
    x0 = hand.tip_position()
    hand.run(0.3)
    assert np.abs(hand.tip_position() - x0).max() < 5e-6
    # every finger can move several mm in any direction: joints are well inside their limits
    q = hand.joint_positions()
    for f in range(hand.n):
        for j, name in enumerate(("abduction", "flexion", "middle")):
            lo, hi = hand.model.joint(f"{hand.fingers[f]}_{name}").range
            assert lo + np.deg2rad(4) < q[f, j] < hi - np.deg2rad(4)
    assert hand.data.ncon == 0  # no finger touches another or the palm


# ---------------------------------------------------------------- contacts (no mixing of two geoms' parameters)
def _contact_arrays(m: mujoco.MjModel) -> dict[str, np.ndarray]:
    return {
        k: getattr(m, k).copy() for k in ("geom_priority", "geom_condim", "geom_solref", "geom_solimp", "geom_friction")
    }


@pytest.mark.parametrize("scene", ["wall", "table"])
def test_contact_parameters_have_one_source(scene):
    """The shipped XML alone and a Hand's model carry the same contact parameters: those of params.py."""
    with resources.as_file(resources.files("dlrhit_gym.assets") / f"scene_{scene}.xml") as path:
        raw = mujoco.MjModel.from_xml_path(str(path))
    hand = load_model(scene, FINGERS, HandParams())
    for k, v in _contact_arrays(raw).items():
        np.testing.assert_array_equal(getattr(hand, k), v, err_msg=k)
    c = HandParams().contact
    s = raw.geom("surface").id
    np.testing.assert_array_equal(raw.geom_solref[s], getattr(c, scene).solref)
    assert raw.geom_priority[s] > raw.geom_priority[raw.geom("index_tip").id]


def _touching(m, d, geom, other):
    return [k for k in range(d.ncon) if {d.contact.geom1[k], d.contact.geom2[k]} == {geom, other}]


def _assert_contact_is(c, spec):
    np.testing.assert_array_equal(c.solref, spec.solref)
    np.testing.assert_array_equal(c.solimp, spec.solimp)
    mu, spin, roll = spec.friction  # MuJoCo's contact friction: (slide, slide, spin, roll, roll)
    np.testing.assert_array_equal(c.friction, (mu, mu, spin, roll, roll))
    assert c.dim == spec.condim


def test_simulated_contacts_carry_exactly_the_declared_parameters():
    """MuJoCo itself is the referee: the contacts it generates use one geom's parameters whole, also when
    the two geoms declare very different ones (an override makes them differ more)."""
    import dataclasses

    from dlrhit_gym.sim.params import ContactParams, ContactSpec

    surface = ContactSpec((0.003, 0.9), (0.96, 0.98, 0.002, 0.4, 3.0), (0.42, 0.004, 0.0002), 3)
    params = dataclasses.replace(HandParams(), contact=dataclasses.replace(ContactParams(), wall=surface))
    for p in (HandParams(), params):
        hand = Hand(scene="wall", fingers=("index",), params=p, seed=0)
        hand.set_target(hand.target - 0.015 * hand.surface.normal, stiffness=[[500, 500, 500]])  # 4 mm beyond
        hand.run(1.0)
        m, d = hand.model, hand.data
        ids = _touching(m, d, hand.index.tip_geom[0], m.geom("surface").id)
        assert ids, "the fingertip does not touch the wall"
        for k in ids:
            _assert_contact_is(d.contact[k], p.contact.wall)
    # an object resting on the table and touched by a fingertip: the object's parameters, both contacts
    hand = Hand(scene="table", fingers=("index",), seed=0)
    m, d = hand.model, hand.data
    obj = m.geom("object_sphere").id
    tip = hand.index.tip_geom[0]
    adr = m.jnt_qposadr[m.joint("object_sphere").id]
    r = m.geom_size[obj, 0]
    d.qpos[adr : adr + 3] = d.geom_xpos[tip] + np.array([0.0, 0.0, -(r + 0.006)])
    d.mocap_pos[m.body("surface").mocapid[0], 2] = d.qpos[adr + 2] - r + 1e-4
    mujoco.mj_forward(m, d)
    c = HandParams().contact
    for other in (tip, m.geom("surface").id):
        ids = _touching(m, d, obj, other)
        assert ids, f"the object does not touch {m.geom(other).name}"
        for k in ids:
            _assert_contact_is(d.contact[k], c.object)


def test_geometry_overrides_reach_the_plant_and_the_controller():
    """A longer proximal link moves the true fingertip and the controller's x(q̄(θ)) alike: plant and
    controller are built from the same HandParams (forward kinematics of MuJoCo is the referee)."""
    import dataclasses

    base = HandParams()
    longer = dataclasses.replace(base, geometry=dataclasses.replace(base.geometry, proximal_length=0.065))
    tips = {}
    for name, p in (("nominal", base), ("longer", longer)):
        hand = Hand(scene="free", fingers=("index",), params=p, seed=0, perfect_sensors=True)
        m = hand.model
        assert m.body_pos[m.body("index_medial").id][0] == pytest.approx(p.geometry.proximal_length)
        np.testing.assert_allclose(hand.controller_tip_position(), hand.tip_position(), atol=2e-4)  # spring sag
        tips[name] = hand.tip_position()[0]
    # same joint posture, 10 mm more link: the fingertip moves by 10 mm along the proximal link
    assert np.linalg.norm(tips["longer"] - tips["nominal"]) == pytest.approx(0.010, rel=0.02)
