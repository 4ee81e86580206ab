"""The platform a recorded number was computed on: what must match for a rerun to give it bit for bit.

The same versions do not make the same floats.  numpy picks its SIMD loops by the CPU (``__cpu_dispatch__``),
OpenBLAS its dot and matrix kernels by the core it detects, MKL and oneDNN under torch theirs by the
instruction sets, numba compiles for the host CPU, and environment variables override each choice.  Another
CPU therefore rounds differently in the last bit.  A recording (the golden trajectories, the golden training
runs, the shipped agents' evaluations) stores :func:`fingerprint`; a rerun demands bit-identical numbers only
where :func:`same_platform` holds, and a tolerance of rounding elsewhere.  A leaf: it imports nothing of the
package.
"""

from __future__ import annotations

import importlib.metadata as md
import os
import platform as _platform
import sys
from pathlib import Path

SIM_PACKAGES = ("mujoco", "numpy", "numba")
RL_PACKAGES = ("torch", "stable-baselines3", "gymnasium")
KERNEL_ENV = (
    "NPY_DISABLE_CPU_FEATURES",
    "NPY_ENABLE_CPU_FEATURES",
    "OPENBLAS_CORETYPE",
    "MKL_ENABLE_INSTRUCTIONS",
    "MKL_CBWR",
    "MKL_DEBUG_CPU_TYPE",
    "ATEN_CPU_CAPABILITY",
    "ONEDNN_MAX_CPU_ISA",
    "DNNL_MAX_CPU_ISA",
    "NUMBA_CPU_NAME",
    "NUMBA_CPU_FEATURES",
    "GLIBC_TUNABLES",
)
"""Environment variables that change which kernels the libraries run, and so the last bits of their results."""
_SIMD_FLAGS = ("sse4_2", "avx", "avx2", "fma", "f16c", "avx512f", "avx512bw", "avx512vl", "avx512_vnni", "amx_tile")


def versions(with_rl: bool = False) -> dict[str, str]:
    """The installed versions of the packages the numbers depend on (the learner's too with ``with_rl``)."""
    names = SIM_PACKAGES + (RL_PACKAGES if with_rl else ())
    return {n: md.version(n) for n in names}


def cpu() -> dict[str, str]:
    """The CPU as the kernels see it: vendor, model and the SIMD instruction sets they dispatch on."""
    info = {"machine": _platform.machine()}
    cpuinfo = Path("/proc/cpuinfo")
    if sys.platform.startswith("linux") and cpuinfo.is_file():
        fields: dict[str, str] = {}
        for line in cpuinfo.read_text(errors="replace").splitlines():
            if not line.strip():
                break  # the first processor is enough: the cores of one machine are alike
            key, _, value = line.partition(":")
            fields[key.strip()] = value.strip()
        for key, name in (("vendor_id", "vendor"), ("model name", "model"), ("cpu family", "family")):
            if key in fields:
                info[name] = fields[key]
        flags = set(fields.get("flags", fields.get("Features", "")).split())
        info["simd"] = " ".join(f for f in _SIMD_FLAGS if f in flags)
    else:
        info["model"] = _platform.processor()
    return info


def numpy_dispatch() -> str:
    """The SIMD targets numpy's dispatched loops run here (a subset of ``__cpu_dispatch__``)."""
    from numpy._core import _multiarray_umath as umath

    return " ".join(f for f in umath.__cpu_dispatch__ if umath.__cpu_features__.get(f))


def fingerprint(with_rl: bool = False) -> dict:
    """What a bit-identical rerun needs to match: versions, CPU, numpy's active dispatch targets, the kernel
    environment variables that are set and, with ``with_rl``, torch's CPU capability."""
    out = {
        "versions": versions(with_rl),
        "cpu": cpu(),
        "numpy_dispatch": numpy_dispatch(),
        "kernel_env": {k: os.environ[k] for k in KERNEL_ENV if k in os.environ},
    }
    if with_rl:
        import torch

        out["torch_cpu_capability"] = torch.backends.cpu.get_cpu_capability()
    return out


def same_platform(recorded: dict | None, now: dict) -> bool:
    """Whether ``now`` (a :func:`fingerprint`) is the platform of ``recorded``; a recording without one never is."""
    return recorded is not None and recorded == now


def differences(recorded: dict | None, now: dict) -> str:
    """The fields in which two fingerprints differ, for a message."""
    if recorded is None:
        return "the recording names no platform"
    keys = sorted(set(recorded) | set(now))
    return "; ".join(f"{k}: {recorded.get(k)!r} here {now.get(k)!r}" for k in keys if recorded.get(k) != now.get(k))
