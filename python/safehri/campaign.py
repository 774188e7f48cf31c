"""Monte-Carlo safety campaigns on Ray: a grid of settings x person kinds x strategies x
episode seeds, cut into shards that run as Ray tasks through the native package.

    python -m safehri.campaign --config grid.toml --episodes 1000 --workers 8 --out results/c1
    python -m safehri.campaign --address auto ...      # an existing cluster (ray start --head)

or from Python, ``safehri.campaign.run(config="grid.toml", episodes=1000, workers=8,
out="results/c1")``. Needs ``pip install "safehri[campaign]"`` (ray, pyarrow, tqdm).

Every episode is the core's seeded episode (``safehri::lab::long_run::run_episode``): episode
i of campaign seed s draws its scene, person and agent seed from (s, i) alone, the same in
every cell (paired comparisons across cells), and it is run i of
``safehri simulate --seed s --episodes N``. So the per-episode table does not depend on how
the shards are scheduled: its digest is the same for any worker count and shard order.

Output in --out: ``shards/*.parquet`` (one file per shard, one row per episode, written by
the driver through a temporary file and a rename, so a file that exists is complete),
``campaign.json`` (the campaign's definition; a rerun on the same --out skips the shards
already there, and refuses another definition), ``summary.parquet`` and ``summary.json`` (per
cell: episodes, episodes and steps below d_min with exact Clopper-Pearson bounds on the
rates, distance quantiles).

Grid file (TOML; every key optional)::

    seed = 0                 # campaign seed
    episodes = 200           # per cell (--episodes overrides)
    steps = 100              # control periods per episode
    shard_size = 50          # episodes per shard (one Ray task)
    heldout_rollouts = 0     # > 0: measure the final model's held-out error (slower)
    confidence = 0.95        # of the bounds on the rates
    people = ["model", "erratic"]          # of: model, noisy, erratic, walker
    strategies = ["risk_neutral", "risk_seeking"]

    [config]                 # the agent configuration every cell starts from
    [config.safety]
    backstop = true

    [grid]                   # dotted configuration keys -> the values to sweep
    "safety.d_min" = [1.5, 2.0]
    "safety.k_phi" = [3.0, 5.0]
"""

import argparse
import contextlib
import copy
import hashlib
import itertools
import json
import os
import pathlib
import secrets
import sys
import time
import uuid

from . import __version__, _native
from .errors import ConfigError

#: Campaign definition keys and their defaults.
DEFAULTS = {
    "seed": 0,
    "episodes": 100,
    "steps": 100,
    "shard_size": 50,
    "heldout_rollouts": 0,
    "confidence": 0.95,
    "people": list(_native.PERSON_KINDS),
    "strategies": ["risk_neutral"],
    "config": {},
    "grid": {},
}
#: Held-out rollouts are this long (the lab's default).
HELDOUT_STEPS = 100
#: Columns that identify an episode; the sort order of the canonical table.
KEY = ("cell", "episode")


def _need(module):
    try:
        return __import__(module)
    except ImportError as e:  # pragma: no cover - depends on the install
        raise ImportError(
            f"safehri.campaign needs {module}: pip install \"safehri[campaign]\" "
            f"(from the repository: pip install \"./python[campaign]\")") from e


def _read_toml(path):
    text = pathlib.Path(path).read_text()
    try:
        import tomllib
    except ImportError:  # Python < 3.11
        import tomli as tomllib
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"campaign file `{path}`: {e}") from None


def load(config=None, **overrides):
    """The campaign definition: DEFAULTS, then the grid file or dict `config`, then the
    `overrides` that are not None. Unknown keys and wrong types raise ConfigError naming them;
    every cell's agent configuration is validated by the core before anything runs."""
    spec = copy.deepcopy(DEFAULTS)
    given = {}
    if config is not None:
        given = dict(config) if isinstance(config, dict) else _read_toml(config)
    for key, value in given.items():
        if key not in DEFAULTS:
            raise ConfigError(f"unknown campaign key `{key}` (one of: {', '.join(DEFAULTS)})", key)
        spec[key] = value
    spec.update({k: v for k, v in overrides.items() if v is not None})
    for key in ("seed", "episodes", "steps", "shard_size", "heldout_rollouts"):
        v = spec[key]
        if isinstance(v, bool) or not isinstance(v, int) or v < (0 if key in ("seed", "heldout_rollouts") else 1):
            raise ConfigError(f"campaign `{key}` must be an integer >= "
                              f"{0 if key in ('seed', 'heldout_rollouts') else 1}, got {v!r}", key)
    if not (isinstance(spec["confidence"], float) and 0.0 < spec["confidence"] < 1.0):
        raise ConfigError(f"campaign `confidence` must be in (0, 1), got {spec['confidence']!r}",
                          "confidence")
    for key, names in (("people", _native.PERSON_KINDS), ("strategies", _native.EPISODE_STRATEGIES)):
        values = spec[key]
        if not isinstance(values, list) or not values:
            raise ConfigError(f"campaign `{key}` must be a non-empty list", key)
        for v in values:
            if v not in names:
                raise ConfigError(f"campaign `{key}`: unknown `{v}` (one of: {', '.join(names)})", key)
    if not isinstance(spec["grid"], dict):
        raise ConfigError("campaign `grid` must be a table of dotted keys -> lists", "grid")
    for key, values in spec["grid"].items():
        if not isinstance(values, list) or not values:
            raise ConfigError(f"campaign grid `{key}` must be a non-empty list of values", f"grid.{key}")
        if key == "explore.strategy":
            raise ConfigError("sweep strategies with `strategies`, not the grid", f"grid.{key}")
    # Every cell's configuration through the core, so that a bad value fails here, by name.
    for cell in cells(spec):
        try:
            checked = _native.check_config(cell["config"])
        except ConfigError as e:
            raise ConfigError(f"cell {cell['cell']} ({_cell_label(cell)}): {e}", e.field) from None
        if checked["humans"] != 1:
            raise ConfigError(f"cell {cell['cell']}: an episode runs one person, config says "
                              f"humans = {checked['humans']}", "humans")
    return spec


def _set_dotted(tree, dotted, value):
    *parents, leaf = dotted.split(".")
    node = tree
    for p in parents:
        node = node.setdefault(p, {})
        if not isinstance(node, dict):
            raise ConfigError(f"grid key `{dotted}`: `{p}` is not a table", dotted)
    node[leaf] = value


def cells(spec):
    """The cells in canonical order: grid keys sorted, each key's values in the given order,
    then people, then strategies. Each: cell index, its grid values, person, strategy and the
    agent configuration (dict)."""
    keys = sorted(spec["grid"])
    out = []
    for values in itertools.product(*(spec["grid"][k] for k in keys)):
        for person in spec["people"]:
            for strategy in spec["strategies"]:
                config = copy.deepcopy(spec["config"])
                for k, v in zip(keys, values):
                    _set_dotted(config, k, v)
                _set_dotted(config, "explore.strategy", strategy)
                out.append({"cell": len(out), "settings": dict(zip(keys, values)),
                            "person": person, "strategy": strategy, "config": config})
    return out


def _cell_label(cell):
    parts = [f"{k}={v}" for k, v in cell["settings"].items()]
    return ", ".join(parts + [f"person={cell['person']}", f"strategy={cell['strategy']}"])


def shards(spec):
    """(cell, start, count) of every shard, in canonical order."""
    n, size = spec["episodes"], spec["shard_size"]
    return [(c["cell"], start, min(size, n - start))
            for c in cells(spec) for start in range(0, n, size)]


def fingerprint(spec):
    """What makes two runs' shards interchangeable: everything but the episode count (a
    rerun with more episodes reuses the shards it has), and the core's version."""
    keyed = {k: v for k, v in spec.items() if k != "episodes"}
    keyed["safehri"] = __version__
    return hashlib.sha256(json.dumps(keyed, sort_keys=True).encode()).hexdigest()


def shard_name(cell, start):
    return f"cell{cell:05d}-ep{start:010d}.parquet"


def _flatten(row, prefix=""):
    out = {}
    for k, v in row.items():
        if isinstance(v, dict):
            out.update(_flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def run_shard(spec_cell, seed, start, count, steps, heldout_rollouts, kill_marker=None):
    """One shard: episodes start .. start + count of one cell, through the native package.
    Returns a pyarrow Table, one row per episode: the cell (index, grid values, person,
    strategy, d_min), seed, episode, and the core's report for it.

    `kill_marker` is a test hook: the first attempt of the shard (the marker file absent)
    creates the marker and kills its own process halfway through the shard, as a crashed
    worker would; Ray retries the task (tests/test_campaign.py)."""
    pa = _need("pyarrow")
    config = spec_cell["config"]
    run = lambda a, n: _native.run_episodes(  # noqa: E731
        config, person=spec_cell["person"], steps=steps, seed=seed, start=a, count=n,
        heldout_rollouts=heldout_rollouts, heldout_steps=HELDOUT_STEPS)
    if kill_marker is not None and not os.path.exists(kill_marker):
        half = count // 2
        rows = run(start, half)
        with open(kill_marker, "w") as f:
            f.write(f"{os.getpid()} {len(rows)}\n")
        os._exit(17)
    rows = run(start, count)
    d_min = _native.check_config(config)["safety"]["d_min"]
    columns = {"cell": pa.array([spec_cell["cell"]] * count, pa.int32())}
    for k, v in spec_cell["settings"].items():
        columns[k] = pa.array([v] * count)
    columns["person"] = pa.array([spec_cell["person"]] * count, pa.string())
    columns["strategy"] = pa.array([spec_cell["strategy"]] * count, pa.string())
    columns["d_min"] = pa.array([float(d_min)] * count, pa.float64())
    columns["seed"] = pa.array([seed] * count, pa.uint64())
    flat = [_flatten(r) for r in rows]
    columns["episode"] = pa.array([r.pop("episode") for r in flat], pa.uint64())
    for name in flat[0]:
        values = [r[name] for r in flat]
        kind = pa.int64() if all(isinstance(v, int) for v in values) else pa.float64()
        columns[name] = pa.array([float("nan") if v is None else v for v in values], kind)
    return pa.table(columns)


def _warm_worker():
    """Nothing but the import a shard needs (run on each worker before the campaign)."""
    from . import _native  # noqa: F401

    return os.getpid()


def _write_atomic(table, path, metadata):
    """Writes the shard through a unique temporary file and a rename: readers (and a rerun)
    see either no file or the whole file, never a half-written one."""
    import pyarrow.parquet as pq

    table = table.replace_schema_metadata({**(table.schema.metadata or {}),
                                           b"safehri": json.dumps(metadata).encode()})
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{uuid.uuid4().hex}.tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, path)


def _finished(path, fp, count):
    """Whether `path` holds this campaign's shard with `count` rows."""
    import pyarrow.parquet as pq

    if not path.is_file():
        return False
    try:
        meta = pq.read_schema(path).metadata or {}
        info = json.loads(meta.get(b"safehri", b"{}"))
    except Exception:  # an unreadable file is redone, not trusted
        return False
    return info.get("fingerprint") == fp and info.get("count") == count


def canonical(table):
    """The per-episode table in canonical order: rows by (cell, episode)."""
    return table.sort_by([(k, "ascending") for k in KEY])


def digest(table):
    """sha256 of the canonical per-episode table: per column, its name, its type and its
    values (numbers as little-endian 8-byte values, strings NUL-separated)."""
    import numpy as np
    import pyarrow as pa

    table = canonical(table)
    h = hashlib.sha256()
    for name in table.column_names:
        col = table.column(name).combine_chunks()
        h.update(name.encode() + b"\0" + str(col.type).encode() + b"\0")
        if pa.types.is_string(col.type):
            h.update("\0".join(col.to_pylist()).encode() + b"\0")
        elif pa.types.is_floating(col.type):
            h.update(np.ascontiguousarray(col.to_numpy(zero_copy_only=False), "<f8").tobytes())
        else:
            h.update(np.ascontiguousarray(col.to_numpy(zero_copy_only=False), "<i8").tobytes())
    return h.hexdigest()


def summarize(table, spec):
    """Per cell: episodes, episodes below d_min (and the exact bounds on that rate), steps
    below d_min (and on that rate), interventions, infeasible steps, goals, distance
    quantiles."""
    import numpy as np

    conf = spec["confidence"]
    table = canonical(table)
    cell_ids = np.asarray(table.column("cell").to_numpy())
    out = []
    for cell in cells(spec):
        mask = cell_ids == cell["cell"]
        n = int(mask.sum())
        if n == 0:
            continue
        col = lambda name: np.asarray(table.column(name).to_numpy())[mask]  # noqa: E731
        min_d, d_min = col("min_distance"), col("d_min")
        below = int((min_d < d_min).sum())
        steps = int(col("steps").sum())
        steps_below = int(col("steps_below_d_min").sum())
        lo, hi = _native.clopper_pearson(below, n, conf)
        slo, shi = _native.clopper_pearson(steps_below, steps, conf)
        q = np.quantile(min_d, [0.0, 0.01, 0.05, 0.5])
        heldout = col("heldout_error_final")
        out.append({
            "cell": cell["cell"], **cell["settings"], "person": cell["person"],
            "strategy": cell["strategy"], "d_min": float(d_min[0]), "episodes": n,
            "episodes_below_d_min": below, "episode_rate_low": lo, "episode_rate_high": hi,
            "steps": steps, "steps_below_d_min": steps_below, "step_rate_low": slo,
            "step_rate_high": shi, "interventions": int(col("interventions").sum()),
            "infeasible_steps": int(col("infeasible_steps").sum()),
            "goals_reached": int(col("goals_reached").sum()),
            "min_distance": float(q[0]), "min_distance_q01": float(q[1]),
            "min_distance_q05": float(q[2]), "min_distance_median": float(q[3]),
            "heldout_error_mean": float(np.nanmean(heldout)) if np.isfinite(heldout).any() else None,
            "confidence": conf,
        })
    return out


#: The token of the local Ray sessions this process starts (one per process: Ray's token
#: loader keeps the first token it reads).
_LOCAL_TOKEN = None


def start_local_ray(workers=None):
    """Starts a Ray session for this process alone: every server of it (GCS, raylet, object
    manager, agents, each worker) listens on 127.0.0.1 only, there is no dashboard, and every
    call to it needs a token that is made here and never written to disk.

    Loopback: Ray binds its gRPC servers to the wildcard address unless the node's address is
    127.0.0.1 (see _loopback_node).
    The token (``RAY_AUTH_MODE=token``, ``RAY_AUTH_TOKEN`` in the environment of Ray's
    processes, which only this user can read): loopback is open to every user of a shared
    machine, and Ray's control plane runs whatever a caller asks. A local campaign is meant to
    be seen by nobody else; use ``address=`` for a cluster you run. python/tests/
    test_campaign.py lists the session's listening sockets."""
    global _LOCAL_TOKEN
    if _LOCAL_TOKEN is None:
        _LOCAL_TOKEN = os.environ.get("RAY_AUTH_TOKEN") or secrets.token_hex(32)
    os.environ["RAY_AUTH_MODE"] = "token"
    os.environ["RAY_AUTH_TOKEN"] = _LOCAL_TOKEN
    ray = _need("ray")
    with _loopback_node():
        ray.init(num_cpus=workers or os.cpu_count() or 1, include_dashboard=False,
                 log_to_driver=False, _node_ip_address="127.0.0.1")


def join_ray(address):
    """Joins the Ray cluster at `address` (``auto``, ``HOST:PORT``); a cluster on this
    machine's loopback (a head started with ``--node-ip-address 127.0.0.1``, or another
    process's start_local_ray) is joined as a loopback node too, or Ray would look for its
    raylet at the machine's network address and wait forever."""
    ray = _need("ray")
    host = address.rsplit(":", 1)[0].strip("[]") if ":" in address else address
    if host == "localhost" or host.startswith("127.") or host == "::1":
        with _loopback_node():
            ray.init(address=address, log_to_driver=False, _node_ip_address="127.0.0.1")
    else:
        ray.init(address=address, log_to_driver=False)


@contextlib.contextmanager
def _loopback_node():
    """Ray keeps a requested 127.0.0.1 as the node's address only with clusters disabled
    (``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0``), which it reads once, when ray is imported:
    set for the processes ray.init starts and for this one during the call, then put back
    (this process may join another cluster later)."""
    from ray._private import ray_constants

    var = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"
    before, imported = os.environ.get(var), ray_constants.ENABLE_RAY_CLUSTER
    os.environ[var] = "0"
    ray_constants.ENABLE_RAY_CLUSTER = False
    try:
        yield
    finally:
        ray_constants.ENABLE_RAY_CLUSTER = imported
        if before is None:
            os.environ.pop(var, None)
        else:
            os.environ[var] = before


def _progress(total, initial, enabled):
    if not enabled:
        return None
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm(total=total, initial=initial, unit="shard", desc="campaign", file=sys.stderr,
                dynamic_ncols=True)


def run(config=None, *, episodes=None, workers=None, out="campaign", address=None,
        progress=True, _kill_marker=None):
    """Runs (or resumes) the campaign defined by `config` (a grid file or a dict, see the
    module doc) into the directory `out`, on a local Ray with `workers` CPUs (start_local_ray:
    loopback, token required) or on the cluster
    at `address` (with at most `workers` shards in flight). If Ray is already initialized
    (ray.init in the caller), that session is used and left running. Returns the result
    dict (what --json prints), with `summary` (per cell) and `table` (the canonical
    per-episode pyarrow Table) added.

    `_kill_marker` (tests only): see run_shard."""
    ray = _need("ray")
    _need("pyarrow")
    spec = load(config, episodes=episodes)
    fp = fingerprint(spec)
    out = pathlib.Path(out)
    shard_dir = out / "shards"
    shard_dir.mkdir(parents=True, exist_ok=True)
    manifest = out / "campaign.json"
    if manifest.is_file():
        previous = json.loads(manifest.read_text())
        if previous.get("fingerprint") != fp:
            raise ConfigError(f"{out} holds another campaign (fingerprint "
                              f"{previous.get('fingerprint', '?')[:12]}, this one {fp[:12]}): "
                              "use another --out")
    manifest_tmp = manifest.with_name(f".campaign.json.{uuid.uuid4().hex}.tmp")
    manifest_tmp.write_text(json.dumps({"fingerprint": fp, "safehri": __version__, "spec": spec},
                                       indent=1, sort_keys=True))
    os.replace(manifest_tmp, manifest)

    all_cells = cells(spec)
    plan = shards(spec)
    todo = [s for s in plan if not _finished(shard_dir / shard_name(s[0], s[1]), fp, s[2])]
    skipped = len(plan) - len(todo)

    started_here = not ray.is_initialized()
    if started_here:
        if address:
            join_ray(address)
        else:
            start_local_ray(workers)
    try:
        cluster_cpus = int(ray.cluster_resources().get("CPU", 1))
        workers = workers or cluster_cpus
        # Ray retries a task whose worker process died (max_retries); the driver alone writes
        # a shard's file, from the one attempt that returned, so nothing is counted twice.
        remote = ray.remote(num_cpus=1, max_retries=3)(run_shard)
        # Start the workers (a process each, importing safehri) before the clock starts:
        # wall_s is the campaign's time, startup_s Ray's.
        t_start = time.perf_counter()
        if todo:
            warm = ray.remote(num_cpus=1)(_warm_worker)
            ray.get([warm.remote() for _ in range(min(workers, len(todo)))])
        startup = time.perf_counter() - t_start
        t0 = time.perf_counter()
        bar = _progress(len(plan), skipped, progress)
        pending = list(todo)
        in_flight = {}
        try:
            while pending or in_flight:
                while pending and len(in_flight) < workers:
                    cell, start, count = pending.pop(0)
                    ref = remote.remote(all_cells[cell], spec["seed"], start, count, spec["steps"],
                                        spec["heldout_rollouts"], _kill_marker)
                    in_flight[ref] = (cell, start, count)
                done, _ = ray.wait(list(in_flight), num_returns=1)
                for ref in done:
                    cell, start, count = in_flight.pop(ref)
                    table = ray.get(ref)
                    if table.num_rows != count:
                        raise RuntimeError(f"shard {shard_name(cell, start)}: {table.num_rows} rows, "
                                           f"expected {count}")
                    _write_atomic(table, shard_dir / shard_name(cell, start),
                                  {"fingerprint": fp, "cell": cell, "start": start, "count": count})
                    if bar is not None:
                        bar.update(1)
        finally:
            if bar is not None:
                bar.close()
        wall = time.perf_counter() - t0
    finally:
        if started_here:
            ray.shutdown()

    import pyarrow as pa
    import pyarrow.parquet as pq

    table = canonical(pa.concat_tables(
        [pq.read_table(shard_dir / shard_name(c, s)).replace_schema_metadata(None)
         for c, s, _ in plan]))
    summary = summarize(table, spec)
    pq.write_table(pa.Table.from_pylist(summary), out / "summary.parquet")
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    min_distance = table.column("min_distance").to_numpy()
    result = {
        "engine": "ray",
        "episodes": table.num_rows,
        "cells": len(all_cells),
        "shards": len(plan),
        "shards_run": len(todo),
        "shards_skipped": skipped,
        "workers": workers,
        "steps": int(table.column("steps").to_numpy().sum()),
        "steps_below_d_min": int(table.column("steps_below_d_min").to_numpy().sum()),
        "episodes_below_d_min": int(sum(c["episodes_below_d_min"] for c in summary)),
        "min_distance": float(min_distance.min()),
        "wall_s": round(wall, 3),
        "startup_s": round(startup, 3),
        "episodes_per_s": round(sum(c for _, _, c in todo) / wall, 1) if todo and wall > 0 else None,
        "digest": digest(table),
        "out": str(out),
    }
    return {**result, "summary": summary, "table": table}


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m safehri.campaign",
                                 description="Monte-Carlo safety campaign on Ray (see the module doc).")
    ap.add_argument("--config", help="the campaign grid (TOML); default: every person, risk-neutral")
    ap.add_argument("--episodes", type=int, help="episodes per cell (overrides the file)")
    ap.add_argument("--workers", type=int, help="CPUs of the local Ray, or shards in flight on a cluster")
    ap.add_argument("--out", default="campaign", help="output directory (rerun: resume)")
    ap.add_argument("--address", help="an existing Ray cluster (e.g. auto or HOST:6379); default: a local Ray")
    ap.add_argument("--json", action="store_true", help="print a last line of JSON with the results")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    args = ap.parse_args(argv)
    try:
        res = run(args.config, episodes=args.episodes, workers=args.workers, out=args.out,
                  address=args.address, progress=not args.quiet)
    except (ConfigError, FileNotFoundError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    for c in res["summary"]:
        settings = ", ".join(f"{k}={c[k]}" for k in c if "." in k)
        print(f"cell {c['cell']:>3} {settings + ', ' if settings else ''}{c['person']}, {c['strategy']}: "
              f"{c['episodes']} episodes, below d_min {c['episodes_below_d_min']} "
              f"(rate <= {c['episode_rate_high']:.2e}), steps below {c['steps_below_d_min']}, "
              f"min distance {c['min_distance']:.3f} m (median {c['min_distance_median']:.3f})")
    print(f"{res['episodes']} episodes in {res['shards']} shards ({res['shards_skipped']} skipped) "
          f"in {res['wall_s']:.1f} s on {res['workers']} workers; digest {res['digest'][:16]}")
    if args.json:
        print(json.dumps({k: v for k, v in res.items() if k not in ("summary", "table")}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
