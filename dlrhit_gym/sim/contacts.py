"""Contact forces read from MuJoCo's solver, in one place: the TRUE forces that the Hand reports
(:meth:`~dlrhit_gym.Hand.tip_force`), the envs put in ``info`` and their success checks sample."""

from __future__ import annotations

import mujoco
import numpy as np


def contact_forces(model: mujoco.MjModel, data: mujoco.MjData, geoms) -> np.ndarray:
    """Net contact force (k,3) [N, world frame] on each geom of ``geoms`` from all of its contacts.

    Elliptic cones: the contact-frame forces straight from ``efc_force``, for all contacts at once;
    pyramidal cones: MuJoCo's ``mj_contactForce`` per contact.
    """
    geoms = np.asarray(geoms)
    out = np.zeros((len(geoms), 3))
    if data.ncon == 0:
        return out
    con = data.contact
    g1, g2, adr, dim = con.geom1, con.geom2, con.efc_address, con.dim
    if model.opt.cone != mujoco.mjtCone.mjCONE_ELLIPTIC:  # pyramidal: let MuJoCo convert
        f6 = np.zeros(6)
        for k in range(data.ncon):
            mujoco.mj_contactForce(model, data, k, f6)
            fw = con.frame[k].reshape(3, 3).T @ f6[:3]
            out[geoms == g2[k]] += fw
            out[geoms == g1[k]] -= fw
        return out
    ok = adr >= 0
    if not np.any(ok):
        return out
    idx = adr[ok, None] + np.arange(3)
    f_local = data.efc_force[np.minimum(idx, data.nefc - 1)]
    f_local[dim[ok] < 3, 1:] = 0.0  # frictionless contacts carry the normal force only
    fw = np.einsum("kji,kj->ki", con.frame[ok].reshape(-1, 3, 3), f_local)  # force of geom1 on geom2
    on2 = g2[ok][None, :] == geoms[:, None]
    on1 = g1[ok][None, :] == geoms[:, None]
    out += on2 @ fw - on1 @ fw
    return out


def geom_owners(model: mujoco.MjModel, link_bodies, palm_body: int) -> np.ndarray:
    """Which finger each geom of ``model`` belongs to: f for a geom on finger f's links (``link_bodies[f]``,
    body ids), ``len(link_bodies)`` for the palm (``palm_body``), −1 outside the hand."""
    owner = np.full(model.ngeom, -1)
    for f, bodies in enumerate(link_bodies):
        owner[np.isin(model.geom_bodyid, bodies)] = f
    owner[model.geom_bodyid == palm_body] = len(link_bodies)
    return owner


def object_contacts(data: mujoco.MjData, geom: int, owner: np.ndarray, n_fingers: int) -> tuple[int, bool]:
    """(how many of the ``n_fingers`` fingers touch ``geom`` with any link, whether it touches anything outside
    the hand), with ``owner`` from :func:`geom_owners`."""
    if data.ncon == 0:
        return 0, False
    g1, g2 = data.contact.geom1, data.contact.geom2
    mine = (g1 == geom) | (g2 == geom)
    others = owner[np.where(g1[mine] == geom, g2[mine], g1[mine])]
    return int(np.unique(others[(others >= 0) & (others < n_fingers)]).size), bool(np.any(others < 0))
