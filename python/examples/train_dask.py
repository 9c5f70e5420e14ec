# SPDX-License-Identifier: Apache-2.0
"""Train a prior on a Dask cluster: each log's sufficient statistics on a worker, merged per
person, the prior fitted once from the merged sums (the same prior as one process would fit).

usage: python3 train_dask.py OUT.prior FOLDER...   (each FOLDER one person's logs)
"""
import os
import sys

from dask.distributed import Client, LocalCluster

import takens


def stats_by_person(client, folders, **options):
    """One PriorStats per folder: the folder's logs' statistics, made on the workers, merged."""
    futures = {}
    for folder in folders:
        logs = sorted(os.path.join(folder, f) for f in os.listdir(folder) if f.endswith(".csv"))
        futures[folder] = client.map(takens.prior_stats, logs, group=folder, pure=False, **options)
    groups = []
    for folder, parts in futures.items():
        merged = None
        for part in client.gather(parts):
            if merged is None:
                merged = part
            else:
                merged.merge(part)
        groups.append(merged)
    return groups


def main():
    out, folders = sys.argv[1], sys.argv[2:]
    with LocalCluster(n_workers=2, threads_per_worker=1) as cluster, Client(cluster) as client:
        prior = takens.fit_prior(stats_by_person(client, folders))
    prior.save(out)
    print(f"{out}: {prior!r}, trained on {len(prior.groups)} groups")


if __name__ == "__main__":
    main()
