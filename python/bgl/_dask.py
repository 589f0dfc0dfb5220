"""Sweeps on Dask: the sweep is cut into one shard per worker thread (`bgl sweep --shard
I/N`'s slices); each task loads the model from its text, sets the session's values and
runs its slice, and the rows come back in the order of the runs."""


def _shard(text, values, sets, summaries, shard, stop, rtol):
    from bgl import Model

    model = Model(text, name="model.bgl")
    model.set(**values)
    return model.sweep_shard(sets, summaries, shard=shard, jobs=1, stop=stop, rtol=rtol)


def sweep(client, text, values, sets, summaries, stop, rtol):
    workers = client.scheduler_info()["workers"].values()
    count = max(1, sum(w.get("nthreads", 1) for w in workers))
    shards = [f"{k}/{count}" for k in range(1, count + 1)]
    futures = client.map(
        _shard,
        [text] * count,
        [values] * count,
        [sets] * count,
        [summaries] * count,
        shards,
        [stop] * count,
        [rtol] * count,
        pure=False,
    )
    names, rows = None, []
    for shard_names, shard_rows in client.gather(futures):
        names = shard_names
        rows.extend(shard_rows)
    return names, rows
