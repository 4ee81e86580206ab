"""Where the gain benchmark's runs execute: in-process, a local process pool, or a Ray cluster; all give
the numbers of a serial run (runs are independent and seeded).
"""

from __future__ import annotations

import os
import sys
import warnings
from collections.abc import Sequence

from ..sim.hand import Hand
from ..sim.stability import StabilityWarning
from .design import RunConfig
from .protocol import PROTOCOL, Protocol, measure


def warm_up() -> None:
    """Compile (or load from numba's cache) the tick kernel once, before worker processes start."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", StabilityWarning)
        Hand(scene="wall", fingers=("index",), seed=0).run(0.001)


def _worker_init() -> None:
    warnings.simplefilter("ignore", StabilityWarning)
    warm_up()


def _progress(total: int, enabled: bool):
    from tqdm import tqdm

    return tqdm(
        total=total, desc="gains", unit="run", disable=not enabled, mininterval=0.5 if sys.stderr.isatty() else 15.0
    )


def run_local(
    configs: Sequence[RunConfig], workers: int = 1, protocol: Protocol = PROTOCOL, progress: bool = True
) -> list[dict]:
    """Every run, in the order of ``configs``: serially in this process (``workers`` ≤ 1) or over a pool
    of ``workers`` spawned processes."""
    results: list[dict] = []
    with _progress(len(configs), progress) as bar:
        if workers <= 1 or len(configs) <= 1:
            for c in configs:
                results.append(measure(c, protocol))
                bar.update()
            return results
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        warm_up()  # the workers load the cached kernel instead of each compiling it
        with ProcessPoolExecutor(workers, mp_context=mp.get_context("spawn"), initializer=_worker_init) as ex:
            for row in ex.map(measure, configs, [protocol] * len(configs), chunksize=2):
                results.append(row)
                bar.update()
    return results


def run_ray(
    configs: Sequence[RunConfig],
    address: str,
    workers: int | None = None,
    protocol: Protocol = PROTOCOL,
    progress: bool = True,
) -> list[dict]:
    """The same runs as tasks on a Ray cluster at ``address`` (``"auto"``, ``"ray://host:10001"``, …), or on
    a Ray instance started here for the sweep with ``address="local"`` (``workers`` CPUs).  Every node needs
    dlrhit-gym installed (``pip install 'dlrhit-gym[ray]'``).  Results come back in the order of ``configs``."""
    try:
        import ray
    except ImportError:
        raise RuntimeError(
            "--ray needs Ray, an optional extra of dlrhit-gym: pip install 'dlrhit-gym[ray]' (or pip install ray)"
        ) from None
    started = not ray.is_initialized()
    if started:
        kwargs = {"include_dashboard": False, "log_to_driver": False}
        if address == "local":
            ray.init(num_cpus=workers or os.cpu_count() or 1, **kwargs)
        else:
            ray.init(address=address, **kwargs)
    try:
        task = ray.remote(num_cpus=1)(_ray_measure)
        pending = {task.remote(c, protocol): i for i, c in enumerate(configs)}
        results: list[dict | None] = [None] * len(configs)
        with _progress(len(configs), progress) as bar:
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1)
                for ref in done:
                    results[pending.pop(ref)] = ray.get(ref)
                    bar.update()
        return results  # type: ignore[return-value]
    finally:
        if started:
            ray.shutdown()


def _ray_measure(cfg: RunConfig, protocol: Protocol) -> dict:
    warnings.simplefilter("ignore", StabilityWarning)
    return measure(cfg, protocol)
