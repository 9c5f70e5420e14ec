# SPDX-License-Identifier: Apache-2.0
"""The prior from Python: per-file statistics that merge exactly (on a Dask cluster too), the
file, the streaming gated core and the batch form, and their errors."""
import os
import pickle
import sys

import numpy as np
import pytest

import takens

EXAMPLES = os.path.join(os.path.dirname(__file__), "..", "examples")


def write_walks(folder, people=2, trials=2, frames=800):
    """Logs of a made-up three-site walk, one folder per person."""
    folders = []
    t = np.arange(frames) / 100.0
    for p in range(people):
        d = os.path.join(folder, f"person{p}")
        os.makedirs(d, exist_ok=True)
        for k in range(trials):
            rng = np.random.default_rng(10 * p + k)
            a = np.stack([np.sin(2 * np.pi * (1.0 + 0.1 * p) * t + c + k) * (1 + 0.2 * c)
                          for c in range(9)], axis=1) + 0.05 * rng.standard_normal((frames, 9))
            takens.write_log(os.path.join(d, f"{k}.csv"),
                             takens.Log(t, a, sites=["Root", "LeftFoot", "RightFoot"],
                                        rate_hz=100))
        folders.append(d)
    return folders


def logs_of(folder):
    return sorted(os.path.join(folder, f) for f in os.listdir(folder) if f.endswith(".csv"))


def test_merged_statistics_give_the_prior_of_train(tmp_path):
    folders = write_walks(str(tmp_path))
    groups = []
    for f in folders:
        parts = [takens.prior_stats(log, group=f) for log in logs_of(f)]
        for p in parts[1:]:
            parts[0].merge(p)
        groups.append(parts[0])
    merged = takens.fit_prior(groups)
    whole = takens.train(folders, str(tmp_path / "walk.prior"))
    np.testing.assert_allclose(merged.weights, whole.weights, rtol=0, atol=1e-12)
    again = takens.Prior(tmp_path / "walk.prior")
    assert np.array_equal(again.weights, whole.weights)
    assert again.groups == folders and again.horizon == 100
    assert again.window == whole.window == merged.window > 1
    # Pickled statistics (what Dask sends between processes) are the same sums.
    restored = pickle.loads(pickle.dumps(groups[0]))
    assert restored.origins == groups[0].origins
    np.testing.assert_array_equal(takens.fit_prior([restored, groups[1]]).weights, merged.weights)


def test_dask_local_cluster_trains_the_single_process_prior(tmp_path):
    pytest.importorskip("dask.distributed", reason="python3-distributed not installed")
    folders = write_walks(str(tmp_path), people=3, trials=2, frames=600)
    sys.path.insert(0, EXAMPLES)
    import train_dask
    from dask.distributed import Client, LocalCluster
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        prior = takens.fit_prior(train_dask.stats_by_person(client, folders))
    single = takens.train(folders)
    np.testing.assert_allclose(prior.weights, single.weights, rtol=0, atol=1e-12)


def test_the_gated_anticipator_and_the_batch_form(tmp_path):
    folders = write_walks(str(tmp_path))
    prior = takens.train(folders)
    walk = takens.read_log(logs_of(folders[0])[0]).accel
    a = takens.Anticipator(9, 100, 80, prior=prior, dtype="float64")
    assert a.method == "prior"
    out = a.run(walk, 20, stride=50)
    assert out.shape[1:] == (20, 9) and np.isfinite(out).all()
    hold = np.mean([(walk[100 + 50 * i - 1 + 20] - walk[100 + 50 * i - 1]) ** 2
                    for i in range(len(out) - 1)])
    err = np.mean([(out[i, -1] - walk[100 + 50 * i - 1 + 20]) ** 2 for i in range(len(out) - 1)])
    assert err < hold  # it learnt the walk
    f = takens.forecast(walk[:100], 20, delays=80, prior=prior)
    assert f.shape == (20, 9) and np.isfinite(f).all()


def test_errors_name_what_does_not_fit(tmp_path):
    folders = write_walks(str(tmp_path), people=1, trials=1)
    prior = takens.train(folders, horizon=0.2, window=0.3)  # one short trial
    with pytest.raises(ValueError, match="trained for 9 channels"):
        takens.Anticipator(6, prior=prior)
    with pytest.raises(ValueError, match="goes with method 'prior'"):
        takens.Anticipator(9, method="robust", prior=prior)
    with pytest.raises(ValueError, match="needs prior="):
        takens.Anticipator(9, method="prior")
    with pytest.raises(FileNotFoundError):
        takens.Prior(tmp_path / "absent.prior")
    (tmp_path / "bad.prior").write_bytes(b"TAKPRIOR" + b"\0" * 40)
    with pytest.raises(ValueError, match="bad.prior"):
        takens.Prior(tmp_path / "bad.prior")
    with pytest.raises(ValueError, match="horizon"):
        takens.forecast(np.zeros((100, 9)), 21, delays=80, prior=prior)
