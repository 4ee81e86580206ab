"""Which learner trains a run: Stable-Baselines3 (torch, the ``rl`` extra) or SBX (JAX, the ``jax`` extra), and
how XLA's threads are set before JAX is imported.  A leaf beside :mod:`.extras`: it imports nothing of the
learning side, and JAX only where a run asks for it.

``--algo`` names the algorithm (``sac``, ``tqc``, ``crossq``, ``ppo``) and ``--backend`` the library
(``auto``, ``sb3``, ``sbx``): one algorithm has one set of hyperparameters (the config's ``[sac]`` table, with
an optional ``[tqc]`` / ``[crossq]`` table over it) whatever library runs it, and a saved model says which
library wrote it (:func:`saved_model`).  ``auto`` takes the fastest path installed that can run the recipe:
SBX for SAC, TQC and CrossQ where the ``jax`` extra is installed and the run has neither demonstrations nor
residual actions (those patch SB3's torch internals), SB3 otherwise; PPO always trains on SB3.
"""

from __future__ import annotations

import importlib.util
import inspect
import json
import os
import sys
import zipfile
from pathlib import Path

from .extras import require

ALGOS = ("sac", "tqc", "crossq", "ppo")
BACKENDS = ("auto", "sb3", "sbx")
SB3_ALGOS = ("sac", "ppo")
SBX_ALGOS = ("sac", "tqc", "crossq")
SBX_CLASSES = {"sac": "SAC", "tqc": "TQC", "crossq": "CrossQ"}
SBX_POLICY_MODULES = {"sbx.sac.policies": "sac", "sbx.tqc.policies": "tqc", "sbx.crossq.policies": "crossq"}
XLA_ONE_THREAD = "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"
INSTALL_JAX = "pip install 'dlrhit-gym[jax]'"


def sbx_installed() -> bool:
    """Whether SBX and JAX can be imported (without importing them)."""
    return all(importlib.util.find_spec(m) is not None for m in ("sbx", "jax", "flax", "optax"))


def resolve_backend(algo: str, backend: str = "auto", demos: bool = False, residual: bool = False) -> tuple[str, str]:
    """``(backend, why)``: the library that trains ``algo`` ("sb3" or "sbx") and a few words on the choice.

    ValueError for an unknown algorithm or backend or a combination no library runs (TQC and CrossQ on SB3,
    PPO on SBX, demonstrations or residual actions on SBX); :class:`~.extras.MissingDependency` naming the
    ``jax`` extra where SBX is asked for, or needed, and not installed."""
    if algo not in ALGOS:
        raise ValueError(f"algo must be one of {ALGOS}, got {algo!r} (tqc and crossq need the jax extra)")
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if backend == "sb3" and algo not in SB3_ALGOS:
        raise ValueError(f"{algo} trains on SBX only (--backend sbx or auto, {INSTALL_JAX}); SB3 runs {SB3_ALGOS}")
    if backend == "sbx" and algo not in SBX_ALGOS:
        raise ValueError(f"{algo} trains on SB3 only (--backend sb3 or auto); SBX runs {SBX_ALGOS}")
    sb3_only = "demonstrations" if demos else "residual actions" if residual else None
    if backend == "sbx" and sb3_only:
        raise ValueError(f"{sb3_only} patch SB3's torch internals: train them with --backend sb3 (or auto)")
    if sb3_only and algo not in SB3_ALGOS:
        raise ValueError(f"{sb3_only} train SAC on SB3, not {algo}")
    if backend == "auto":
        if algo == "ppo":
            return "sb3", "auto: PPO trains on SB3"
        if sb3_only:
            return "sb3", f"auto: {sb3_only} need SB3"
        if algo == "sac" and not sbx_installed():
            return "sb3", f"auto: SB3 (torch); the faster SBX (JAX) path needs the jax extra, {INSTALL_JAX}"
        require_sbx(f"--algo {algo}")
        return "sbx", "auto: SBX (JAX), the fastest path installed"
    if backend == "sbx":
        require_sbx(f"--algo {algo} --backend sbx")
        return "sbx", "SBX (JAX), as asked"
    return "sb3", "SB3 (torch), as asked"


def require_sbx(purpose: str) -> None:
    """SBX and JAX (the ``jax`` extra) installed, or :class:`~.extras.MissingDependency` naming it; found
    without importing them, so that :func:`configure_xla` can still set XLA's threads."""
    for module in ("jax", "flax", "optax", "sbx"):
        if importlib.util.find_spec(module) is None:
            require(module, "jax", purpose)  # raises, naming the extra


_xla_note: list[str] = []  # what configure_xla did, once per process


def configure_xla(threads: int | None) -> str | None:
    """Set ``XLA_FLAGS`` to one XLA thread (:data:`XLA_ONE_THREAD`) before JAX is imported, where ``threads``
    is 1 or this process is pinned to fewer cores than the machine has (``os.sched_getaffinity``: taskset, a
    CI runner), so that XLA does not oversubscribe them; returns a line for the log the first time it acts
    (None after, or where it leaves XLA's default)."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    pinned = cores < (os.cpu_count() or cores)
    if not (threads == 1 or pinned):
        return None
    if _xla_note:
        return None
    why = "threads 1" if threads == 1 else f"the process is pinned to {cores} of {os.cpu_count()} cores"
    flags = os.environ.get("XLA_FLAGS", "")
    if "intra_op_parallelism_threads" in flags or "xla_cpu_multi_thread_eigen" in flags:
        note = f"XLA threads as XLA_FLAGS sets them ({flags!r}), not changed for {why}"
    elif "jax" in sys.modules:
        note = f"JAX was imported before the run: XLA keeps its threads ({why} asked for one)"
    else:
        os.environ["XLA_FLAGS"] = f"{flags} {XLA_ONE_THREAD}".strip()
        note = f"XLA on one thread ({why}): XLA_FLAGS={os.environ['XLA_FLAGS']!r}"
    _xla_note.append(note)
    return note


def two_cpu_devices() -> bool:
    """Ask JAX for two CPU devices (``jax_num_cpu_devices``; the overlap acts on the second), where its backend
    is not yet initialised; whether it has two."""
    import jax

    try:
        jax.config.update("jax_num_cpu_devices", 2)
    except RuntimeError:  # a JAX operation ran already in this process
        pass
    return len(jax.devices("cpu")) > 1


def sbx_class(algo: str):
    """SBX's class of ``algo`` (after :func:`configure_xla`)."""
    require_sbx(f"--algo {algo} --backend sbx")
    import sbx

    return getattr(sbx, SBX_CLASSES[algo])


def sbx_hyper(cls, hyper: dict) -> tuple[dict, list[str]]:
    """SB3's hyperparameters ``hyper`` as ``cls`` (an SBX class) takes them, and notes on what was dropped:
    those it has no parameter for (CrossQ has no target network, so no ``tau``) and torch's optimiser
    settings in ``policy_kwargs``.  A ``net_arch`` list sizes actor and critic alike (CrossQ: not its
    1024-wide default critic, which runs at 7 env steps/s on a 2-core CPU)."""
    accepted = set(inspect.signature(cls.__init__).parameters)
    kept = {k: v for k, v in hyper.items() if k in accepted}
    notes = [f"{cls.__name__} (SBX) has no {k}: dropped" for k in hyper if k not in accepted]
    policy_kwargs = dict(kept.get("policy_kwargs", {}))
    for k in ("optimizer_class", "optimizer_kwargs"):  # torch's Adam settings (SBX's optimisers are optax's)
        if policy_kwargs.pop(k, None) is not None:
            notes.append(f"policy_kwargs {k} is torch's: dropped for SBX")
    if "policy_kwargs" in kept:
        kept["policy_kwargs"] = policy_kwargs
    return kept, notes


def saved_model(path: Path | str) -> tuple[str, str | None]:
    """``(backend, algo)`` of a saved model zip: "sbx" with "sac", "tqc" or "crossq" where its policy class is
    SBX's, else "sb3" with "sac" (it has an entropy target), "ppo" (a clip range) or None; ValueError where
    ``path`` is no SB3-format zip."""
    try:
        with zipfile.ZipFile(path) as z:
            data = json.loads(z.read("data"))
    except Exception as e:  # not a zip, or not SB3's format
        raise ValueError(f"policy {path} is not a saved Stable-Baselines3 model ({type(e).__name__}: {e})") from e
    if not isinstance(data, dict):
        raise ValueError(f"policy {path} is not a saved Stable-Baselines3 model")
    policy_class = data.get("policy_class")
    module = policy_class.get("__module__", "") if isinstance(policy_class, dict) else ""
    if module in SBX_POLICY_MODULES:
        return "sbx", SBX_POLICY_MODULES[module]
    return "sb3", "sac" if "target_entropy" in data else "ppo" if "clip_range" in data else None
