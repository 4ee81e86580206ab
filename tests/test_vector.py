"""The native vector env (``gym.make_vec(..., vectorization_mode="vector_entry_point")``) and its
Stable-Baselines3 counterpart: the same episodes as Gymnasium's SyncVectorEnv and SB3's DummyVecEnv."""

from __future__ import annotations

import os

import gymnasium as gym
import numpy as np
import pytest

import dlrhit_gym.envs  # noqa: F401
from dlrhit_gym.envs import DLRHitVectorEnv


def _flat(obs):
    return np.concatenate([obs[k] for k in sorted(obs)], -1) if isinstance(obs, dict) else obs


def _assert_same_infos(x: dict, y: dict) -> None:
    """The same keys in the same order, each of the same dtype and values."""
    assert list(x) == list(y)
    for key in x:
        assert x[key].dtype == y[key].dtype, key
        np.testing.assert_array_equal(x[key], y[key], err_msg=key)


@pytest.mark.parametrize("env_id", ["DLRHit/FingerPress-v0", "DLRHit/HandReach-v0"])
def test_native_vector_env_equals_sync_vector_env_across_autoresets(env_id):
    native = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point", max_episode_steps=3)
    sync = gym.make_vec(env_id, num_envs=2, vectorization_mode="sync", max_episode_steps=3)
    assert isinstance(native.unwrapped, DLRHitVectorEnv)
    assert native.unwrapped.threads == min(2, os.cpu_count())  # one thread per env, at most one per CPU
    assert native.observation_space == sync.observation_space and native.action_space == sync.action_space
    a, info_a = native.reset(seed=5)
    b, info_b = sync.reset(seed=5)
    np.testing.assert_array_equal(_flat(a), _flat(b))
    _assert_same_infos(info_a, info_b)
    rng = np.random.default_rng(0)
    ended = 0
    for _ in range(8):  # two episodes of 3 steps and the autoreset steps after them
        act = rng.uniform(-1, 1, native.action_space.shape).astype(np.float32)
        ra, rb = native.step(act), sync.step(act)
        for x, y in zip(ra[:4], rb[:4], strict=True):
            np.testing.assert_array_equal(_flat(x), _flat(y))
        _assert_same_infos(ra[4], rb[4])
        ended += int(np.sum(ra[3]))
    assert ended == 4  # both envs truncated twice
    native.close()
    sync.close()


def test_native_vector_infos_are_gymnasiums_where_the_envs_infos_differ():
    """Gymnasium's own ``VectorEnv._add_info``, env by env, is the referee: the same keys and order, dtypes,
    values and masks where the envs' keys differ (a key of one env only, a text), for numpy scalars, ints,
    mixed types and arrays of other shapes."""
    vec = DLRHitVectorEnv("DLRHit/FingerReach-v0", num_envs=3)
    # "m": an int in the first env, floats after it: the first env's type makes the array's dtype
    same = [
        {"a": 1.5, "n": np.float32(i), "k": i, "ok": i == 1, "m": i and 1.5, "v": np.full(2, i, np.int16)}
        for i in range(3)
    ]
    differ = [dict(same[0]), {**same[1], "sim_unstable": "a velocity above 1000"}, {"v": same[2]["v"], "a": 2}]
    shapes = [{"v": np.zeros(2)}, {"v": np.ones(1)}, {"v": np.full(2, 2.0)}]  # Gymnasium broadcasts the (1,)
    for infos in (same, differ, shapes):
        referee = {}
        for i, info in enumerate(infos):
            referee = gym.vector.VectorEnv._add_info(vec, referee, info, i)
        _assert_same_infos(vec._merge_infos(infos), referee)
    vec.close()


def test_the_pool_passes_over_a_share_left_by_an_interrupted_map():
    """A map stopped while it waited (Ctrl-C) leaves its worker's share in the queue; the next map takes its own."""
    import queue

    from dlrhit_gym.envs.vector import ThreadPool

    pool = ThreadPool([None, None], threads=2)
    stale = queue.SimpleQueue()
    stale.put((pool._ticket, ["an interrupted map's"]))
    stale.put((pool._ticket + 1, ["this map's"]))
    pool._ticket += 1
    assert pool._result(stale) == ["this map's"]
    assert pool.map(lambda i, env: i) == [0, 1]
    pool.close()
    pool.close()  # a second close returns


def test_close_from_another_thread_waits_for_the_map_it_meets():
    """close() called just as a map hands its job to the worker (between the two) waits for that map, which
    returns its results instead of waiting for a worker that has gone."""
    import threading
    import time

    from dlrhit_gym.envs.vector import ThreadPool

    pool = ThreadPool([None, None], threads=2)
    jobs = pool._queues[0][0]

    class ClosingQueue:
        def put(self, job):
            threading.Thread(target=pool.close, daemon=True).start()
            time.sleep(0.2)  # close() has run into the map now
            jobs.put(job)

    pool._queues[0] = (ClosingQueue(), pool._queues[0][1])
    results = []
    mapping = threading.Thread(target=lambda: results.append(pool.map(lambda i, env: i)), daemon=True)
    mapping.start()
    mapping.join(timeout=10)
    assert not mapping.is_alive() and results == [[0, 1]]
    assert pool.map(lambda i, env: 2 * i) == [0, 2]  # closed: the caller alone


def test_a_vector_env_nobody_closes_ends_its_workers():
    """Dropped after stepping, without close(): the env is collected and the pool's threads end."""
    import gc
    import weakref

    vec = DLRHitVectorEnv("DLRHit/FingerReach-v0", num_envs=2, threads=2)
    vec.reset(seed=0)
    vec.step(np.zeros(vec.action_space.shape, np.float32))
    workers, gone = list(vec._pool._workers), weakref.ref(vec)
    del vec
    gc.collect()
    assert gone() is None
    for worker in workers:
        worker.join(timeout=10)
        assert not worker.is_alive()


def test_native_vector_env_checks_its_arguments():
    with pytest.raises(ValueError, match="num_envs"):
        DLRHitVectorEnv("DLRHit/FingerReach-v0", num_envs=0)
    with pytest.raises(ValueError, match="threads"):
        DLRHitVectorEnv("DLRHit/FingerReach-v0", num_envs=2, threads=0)
    envs = DLRHitVectorEnv("DLRHit/FingerReach-v0", num_envs=2)
    with pytest.raises(ValueError, match="seed"):
        envs.reset(seed=[1, 2, 3])
    envs.close()


@pytest.mark.rl
def test_threaded_sb3_vec_env_equals_dummy_vec_env():
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv

    from dlrhit_gym.envs.sb3_vec_env import ThreadedVecEnv

    kw = {"env_kwargs": {"max_episode_steps": 3}, "n_envs": 2, "seed": 3}
    threaded = make_vec_env("DLRHit/FingerReach-v0", vec_env_cls=ThreadedVecEnv, **kw)
    dummy = make_vec_env("DLRHit/FingerReach-v0", vec_env_cls=DummyVecEnv, **kw)
    np.testing.assert_array_equal(threaded.reset(), dummy.reset())
    rng = np.random.default_rng(1)
    for _ in range(7):
        act = rng.uniform(-1, 1, (2, *threaded.action_space.shape)).astype(np.float32)
        (oa, ra, da, ia), (ob, rb, db, ib) = threaded.step(act), dummy.step(act)
        np.testing.assert_array_equal(oa, ob)
        np.testing.assert_array_equal(ra, rb)
        np.testing.assert_array_equal(da, db)
        for x, y in zip(ia, ib, strict=True):
            assert x.keys() == y.keys()
            if "terminal_observation" in x:
                np.testing.assert_array_equal(x["terminal_observation"], y["terminal_observation"])
    threaded.close()
    dummy.close()


def test_vector_throughput_benchmark_times_both_modes_in_alternating_chunks():
    from dlrhit_gym.bench.vector_throughput import vector_steps_per_second

    row = vector_steps_per_second("DLRHit/FingerReach-v0", num_envs=2, steps=2, chunk=2)
    assert row["sync"] > 0 and row["native"] > 0 and np.isfinite(row["speedup"]) and row["speedup"] > 0
    # one chunk: its share of the bare threads' ceiling at that moment is the one speed-up over the one ceiling
    assert row["ceiling"] > 0 and row["share_of_ceiling"] == pytest.approx(row["speedup"] / row["ceiling"])
    with pytest.raises(ValueError, match="chunk"):
        vector_steps_per_second("DLRHit/FingerReach-v0", num_envs=2, steps=4, chunk=5)


def test_cpu_steal_is_the_stolen_share_of_all_cpu_time_between_two_readings(tmp_path, monkeypatch):
    """The share is Δsteal / Δ(all eight times of /proc/stat's cpu line), by hand from two made-up readings."""
    from dlrhit_gym.bench.vector_throughput import CpuSteal

    stat = tmp_path / "stat"
    monkeypatch.setattr(CpuSteal, "STAT", str(stat))
    stat.write_text("cpu  100 0 50 800 10 0 5 35 0 0\ncpu0 1 2 3\n")
    with CpuSteal() as steal:
        stat.write_text("cpu  160 0 70 900 10 0 5 95 0 0\ncpu0 1 2 3\n")  # +60 user +20 system +100 idle +60 steal
    assert steal.share == pytest.approx(60 / 240)
    monkeypatch.setattr(CpuSteal, "STAT", str(tmp_path / "none"))
    with CpuSteal() as steal:
        pass
    assert steal.share is None


# ---------------------------------------------------------------- faults
def _pair(threads: int = 2):
    vec = gym.make_vec("DLRHit/FingerPress-v0", num_envs=2, vectorization_mode="vector_entry_point", threads=threads)
    vec.reset(seed=3)
    return vec, np.zeros(vec.action_space.shape, np.float32)


def test_a_diverging_sub_env_ends_its_own_episode_only():
    """A runaway velocity in sub-env 0 truncates its episode (``sim_unstable`` in its info) and it autoresets;
    sub-env 1 steps on in the same episode, its observations those of an undisturbed twin."""
    vec, zero = _pair()
    twin = gym.make("DLRHit/FingerPress-v0")
    twin.reset(seed=4)  # sub-env 1's seed
    vec.unwrapped.envs[0].unwrapped.hand.data.qvel[:] = 1e4  # beyond the kernel's velocity limit
    obs, reward, terminated, truncated, info = vec.step(zero)
    assert truncated.tolist() == [True, False] and not terminated.any()
    assert info["_sim_unstable"].tolist() == [True, False] and np.all(np.isfinite(obs)) and np.isfinite(reward).all()
    np.testing.assert_array_equal(obs[1], twin.step(zero[1])[0])
    obs, reward, terminated, truncated, info = vec.step(zero)  # sub-env 0 resets (next-step autoreset)
    assert reward[0] == 0.0 and not truncated.any() and np.all(np.isfinite(obs))
    np.testing.assert_array_equal(obs[1], twin.step(zero[1])[0])
    vec.close()


@pytest.mark.parametrize("bad", [0, 1])  # raised on the calling thread, or on a worker thread
def test_a_raising_sub_env_propagates_its_error_and_the_pool_goes_on(bad):
    vec, zero = _pair()
    env = vec.unwrapped.envs[bad]
    good_step = env.step

    def broken(action):
        raise RuntimeError("actuator fault")

    env.step = broken
    with pytest.raises(RuntimeError, match="actuator fault") as e:
        vec.step(zero)
    assert f"in sub-env {bad} of 2" in e.value.__notes__
    env.step = good_step
    vec.reset(seed=3)
    obs, *_ = vec.step(zero)  # no thread was left hanging: the pool steps both again
    assert np.all(np.isfinite(obs))
    vec.close()


def test_close_during_and_after_a_failure_returns():
    """close() while a sub-env's step is still running (and about to raise) waits for it and returns; the
    step's caller gets the error; a second close() returns at once."""
    import threading
    import time

    vec, zero = _pair()
    env = vec.unwrapped.envs[1]  # a worker thread's

    def slow_fault(action):
        time.sleep(0.5)
        raise RuntimeError("encoder lost")

    env.step = slow_fault
    errors = []

    def step():
        try:
            vec.step(zero)
        except RuntimeError as e:
            errors.append(e)

    stepping = threading.Thread(target=step)
    stepping.start()
    time.sleep(0.1)
    closing = threading.Thread(target=vec.close)
    closing.start()
    closing.join(timeout=30)
    stepping.join(timeout=30)
    assert not closing.is_alive() and not stepping.is_alive()
    assert len(errors) == 1 and "encoder lost" in str(errors[0])
    t0 = time.perf_counter()
    vec.close()
    assert time.perf_counter() - t0 < 1.0
