"""Safety campaigns on a local Ray with 2 workers (one Ray session for the module: starting
Ray is the slow part): the same digest for 1 and 2 workers and for shards run in any order,
resume, a killed worker retried with nothing lost or counted twice, the summary's counts; and
the local Ray's listening sockets, each of which must refuse a caller without the token."""

import json
import os

import numpy as np
import pytest

ray = pytest.importorskip("ray")
pa = pytest.importorskip("pyarrow")
import pyarrow.parquet as pq  # noqa: E402

import safehri  # noqa: E402
from safehri import _native, campaign  # noqa: E402

# 2 settings x 2 people x 1 strategy = 4 cells, 3 shards each.
SPEC = {
    "seed": 3,
    "episodes": 12,
    "steps": 60,
    "shard_size": 4,
    "people": ["model", "walker"],
    "strategies": ["risk_neutral"],
    "grid": {"safety.d_min": [1.5, 2.0]},
}


@pytest.fixture(scope="module", autouse=True)
def ray_session():
    campaign.start_local_ray(2)  # what run() starts without an address
    yield
    ray.shutdown()


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("ref")
    return campaign.run(SPEC, workers=2, out=out, progress=False)


def test_shards_and_rows_cover_every_cell_and_episode_once(reference):
    assert reference["engine"] == "ray" and reference["workers"] == 2
    assert (reference["cells"], reference["shards"], reference["shards_skipped"]) == (4, 12, 0)
    table = reference["table"]
    assert table.num_rows == reference["episodes"] == 4 * 12
    keys = set(zip(table.column("cell").to_pylist(), table.column("episode").to_pylist()))
    assert keys == {(c, e) for c in range(4) for e in range(12)}
    files = sorted(os.listdir(os.path.join(reference["out"], "shards")))
    assert len(files) == 12 and all(f.endswith(".parquet") for f in files)
    one = pq.read_table(os.path.join(reference["out"], "shards", files[0]))
    for column in ("safety.d_min", "person", "strategy", "seed", "episode", "steps_below_d_min",
                   "min_distance", "interventions", "infeasible_steps", "goals_reached",
                   "heldout_error_final"):
        assert column in one.column_names, column
    assert one.num_rows == 4


def test_rows_are_the_cores_seeded_episodes(reference):
    # Each row is episode i of the core's seeded run (what `safehri simulate` runs as run i),
    # whichever worker ran it: cell 3 is d_min 2.0 against the walker.
    table = reference["table"]
    direct = _native.run_episodes({"safety": {"d_min": 2.0}}, person="walker", steps=60, seed=3,
                                  start=0, count=12)
    rows = [r for r in table.to_pylist() if r["cell"] == 3]
    assert [r["episode"] for r in rows] == list(range(12))
    for got, want in zip(rows, direct):
        for key in ("steps_below_d_min", "min_distance", "interventions", "infeasible_steps",
                    "goals_reached", "robot_travel"):
            assert got[key] == want[key], key
        assert got["sigma_theta_norm.max"] == want["sigma_theta_norm"]["max"]
        assert (got["person"], got["strategy"], got["safety.d_min"], got["d_min"]) == \
            ("walker", "risk_neutral", 2.0, 2.0)


def test_the_digest_is_the_same_for_one_worker_and_for_shards_in_reverse_order(reference, tmp_path):
    one = campaign.run(SPEC, workers=1, out=tmp_path / "one", progress=False)
    assert one["workers"] == 1 and one["digest"] == reference["digest"]
    # The shards run in this process, last first: the same canonical table.
    spec = campaign.load(SPEC)
    cells = campaign.cells(spec)
    tables = [campaign.run_shard(cells[c], spec["seed"], start, count, spec["steps"], 0)
              for c, start, count in reversed(campaign.shards(spec))]
    assert campaign.digest(pa.concat_tables(tables)) == reference["digest"]
    # And the digest sees a changed value.
    changed = reference["table"].set_column(
        reference["table"].column_names.index("min_distance"), "min_distance",
        pa.array(np.nextafter(reference["table"].column("min_distance").to_numpy(), 0)))
    assert campaign.digest(changed) != reference["digest"]


def test_a_rerun_skips_finished_shards_and_redoes_missing_or_broken_ones(tmp_path):
    out = tmp_path / "resume"
    first = campaign.run(SPEC, workers=2, out=out, progress=False)
    again = campaign.run(SPEC, workers=2, out=out, progress=False)
    assert (again["shards_skipped"], again["shards_run"]) == (12, 0)
    assert again["digest"] == first["digest"]
    shard_dir = out / "shards"
    files = sorted(shard_dir.iterdir())
    files[0].unlink()
    files[5].write_bytes(files[5].read_bytes()[:100])  # a torn file (not ours: we rename)
    fixed = campaign.run(SPEC, workers=2, out=out, progress=False)
    assert (fixed["shards_skipped"], fixed["shards_run"]) == (10, 2)
    assert fixed["digest"] == first["digest"]
    # More episodes reuse the shards already there; no temporary file is left behind.
    more = campaign.run({**SPEC, "episodes": 16}, workers=2, out=out, progress=False)
    assert (more["shards"], more["shards_skipped"], more["episodes"]) == (16, 12, 64)
    assert not [p for p in shard_dir.iterdir() if p.name.startswith(".")]
    # Another campaign is refused on the same directory.
    with pytest.raises(safehri.ConfigError, match="another campaign"):
        campaign.run({**SPEC, "steps": 61}, workers=2, out=out, progress=False)


def test_a_killed_worker_is_retried_with_nothing_lost_or_counted_twice(reference, tmp_path):
    marker = tmp_path / "killed"
    res = campaign.run(SPEC, workers=2, out=tmp_path / "kill", progress=False,
                       _kill_marker=str(marker))
    # A worker process really died mid-shard (after running half its episodes) ...
    pid, done = map(int, marker.read_text().split())
    assert pid != os.getpid() and done == SPEC["shard_size"] // 2
    # ... and the campaign is complete, once: the same rows as the clean run.
    assert res["episodes"] == reference["episodes"] and res["shards_run"] == 12
    keys = list(zip(res["table"].column("cell").to_pylist(), res["table"].column("episode").to_pylist()))
    assert len(keys) == len(set(keys)) == 48
    assert res["digest"] == reference["digest"]


def test_the_summary_counts_and_bounds(reference):
    table = reference["table"].to_pylist()
    summary = json.loads(open(os.path.join(reference["out"], "summary.json")).read())
    assert summary == [{k: c[k] for k in c} for c in reference["summary"]]
    assert len(summary) == 4
    for cell in summary:
        rows = [r for r in table if r["cell"] == cell["cell"]]
        below = sum(r["min_distance"] < r["d_min"] for r in rows)
        assert cell["episodes"] == 12 and cell["episodes_below_d_min"] == below
        assert cell["steps_below_d_min"] == sum(r["steps_below_d_min"] for r in rows)
        assert cell["min_distance"] == min(r["min_distance"] for r in rows)
        assert cell["episode_rate_low"] <= below / 12 <= cell["episode_rate_high"]
        assert 0.0 < cell["step_rate_high"] <= 1.0
        assert cell["min_distance"] <= cell["min_distance_q05"] <= cell["min_distance_median"]
    assert reference["steps_below_d_min"] == sum(c["steps_below_d_min"] for c in summary)
    assert reference["min_distance"] == min(c["min_distance"] for c in summary)
    # k = 0 of n: the exact upper bound 1 - (alpha/2)^(1/n), not a zero-width interval.
    assert _native.clopper_pearson(0, 12) == pytest.approx((0.0, 1 - 0.025 ** (1 / 12)))


def test_the_command_line_prints_a_json_last_line(tmp_path, capsys):
    grid = tmp_path / "grid.toml"
    grid.write_text('seed = 1\nsteps = 40\nshard_size = 3\npeople = ["erratic"]\n'
                    'strategies = ["risk_neutral", "risk_seeking"]\n[config.safety]\nd_min = 1.8\n')
    rc = campaign.main(["--config", str(grid), "--episodes", "6", "--workers", "2",
                        "--out", str(tmp_path / "cli"), "--json", "--quiet"])
    assert rc == 0
    last = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    for key in ("engine", "episodes", "shards", "workers", "shards_skipped", "steps_below_d_min",
                "min_distance", "wall_s", "digest"):
        assert key in last, key
    assert (last["engine"], last["episodes"], last["shards"], last["workers"]) == ("ray", 12, 4, 2)
    assert len(last["digest"]) == 64


@pytest.mark.parametrize("spec, field", [
    ({"bogus": 1}, "bogus"),
    ({"people": ["ghost"]}, "people"),
    ({"strategies": ["external"]}, "strategies"),
    ({"episodes": 0}, "episodes"),
    ({"grid": {"safety.d_min": [1.0, -1.0]}}, "safety.d_min"),
    ({"config": {"humans": 2}}, "humans"),
])
def test_a_bad_campaign_is_refused_before_anything_runs(spec, field, tmp_path):
    with pytest.raises(safehri.ConfigError) as e:
        campaign.run(spec, out=tmp_path / "bad", progress=False)
    if field is not None:
        assert e.value.field == field
    assert not (tmp_path / "bad").exists()


def test_a_cell_adds_up_to_the_cli_simulate_of_the_same_seed(tmp_path):
    # `safehri simulate --seed s --episodes N` runs the same seeded episodes in one process
    # (threads); the campaign's cell through Ray and Parquet must add up to its aggregate.
    cli = os.environ.get("SAFEHRI_CLI")
    if not cli:
        pytest.skip("SAFEHRI_CLI is not set (scripts/test.d/40-python.sh sets it)")
    import subprocess

    spec = {"seed": 5, "episodes": 6, "steps": 80, "shard_size": 4, "people": ["erratic"],
            "strategies": ["risk_seeking"], "heldout_rollouts": 5}
    res = campaign.run(spec, workers=2, out=tmp_path / "vs-cli", progress=False)
    run = subprocess.run([cli, "simulate", "--seed", "5", "--episodes", "6", "--steps", "80",
                          "--person", "erratic", "--strategy", "risk_seeking", "--json", "--quiet",
                          "--threads", "2"], capture_output=True, text=True, check=True)
    agg = json.loads(run.stdout.strip().splitlines()[-1])
    (cell,) = res["summary"]
    assert cell["episodes"] == agg["episodes"] == 6
    for key in ("steps", "steps_below_d_min", "episodes_below_d_min", "interventions",
                "infeasible_steps", "goals_reached", "min_distance"):
        assert cell[key] == agg[key], key
    assert cell["heldout_error_mean"] == pytest.approx(agg["heldout_error_final"], rel=1e-12)


def test_address_joins_an_existing_cluster(tmp_path):
    # The module's Ray is a cluster like any other: a driver in another process joins it with
    # --address (as it would `ray start --head`'s) and computes the same table.
    import subprocess
    import sys

    grid = tmp_path / "grid.toml"
    grid.write_text('seed = 2\nsteps = 30\nshard_size = 2\npeople = ["noisy"]\n')
    address = ray.get_runtime_context().gcs_address
    run = subprocess.run([sys.executable, "-m", "safehri.campaign", "--config", str(grid),
                          "--episodes", "4", "--workers", "2", "--address", address,
                          "--out", str(tmp_path / "joined"), "--json", "--quiet"],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    last = json.loads(run.stdout.strip().splitlines()[-1])
    assert (last["engine"], last["episodes"], last["shards"], last["workers"]) == ("ray", 4, 2, 2)
    local = campaign.run(str(grid), episodes=4, workers=2, out=tmp_path / "local", progress=False)
    assert last["digest"] == local["digest"]


def _listening_sockets_of_this_process_tree():
    """(address, port, pid) of every TCP socket in LISTEN that this process or one of its
    descendants (Ray's GCS, raylet, agents and workers) holds, from /proc."""
    import glob
    import ipaddress

    parents = {}
    for stat in glob.glob("/proc/[0-9]*/stat"):
        try:
            fields = open(stat).read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        parents[int(stat.split("/")[2])] = int(fields[1])
    tree, grew = {os.getpid()}, True
    while grew:
        new = {pid for pid, ppid in parents.items() if ppid in tree} - tree
        tree |= new
        grew = bool(new)
    inode_pid = {}
    for pid in tree:
        for fd in glob.glob(f"/proc/{pid}/fd/*"):
            try:
                link = os.readlink(fd)
            except OSError:
                continue
            if link.startswith("socket:["):
                inode_pid[link[8:-1]] = pid
    found = []
    for table, width in (("/proc/net/tcp", 4), ("/proc/net/tcp6", 16)):
        for row in open(table).read().splitlines()[1:]:
            cols = row.split()
            if cols[3] != "0A" or cols[9] not in inode_pid:  # 0A: LISTEN
                continue
            hex_addr, hex_port = cols[1].split(":")
            raw = bytes.fromhex(hex_addr)
            # /proc prints the address as 32-bit words in host (little-endian) order.
            raw = b"".join(raw[i:i + 4][::-1] for i in range(0, width, 4))
            found.append((ipaddress.ip_address(raw), int(hex_port, 16), inode_pid[cols[9]]))
    return found


# A harmless call for each of the services Ray's servers carry; a server refuses a caller
# without the token on the services it has (a service it lacks is UNIMPLEMENTED either way).
PROBES = ("/ray.rpc.NodeInfoGcsService/GetAllNodeInfo", "/ray.rpc.NodeManagerService/GetSystemConfig",
          "/ray.rpc.CoreWorkerService/NumPendingTasks", "/ray.rpc.ReporterService/HealthCheck",
          "/ray.rpc.ObjectManagerService/Pull")


def _grpc_codes(host, port, metadata):
    import grpc

    codes = []
    with grpc.insecure_channel(f"{host}:{port}") as channel:
        for method in PROBES:
            try:
                channel.unary_unary(method)(b"", timeout=5, metadata=metadata)
                codes.append(grpc.StatusCode.OK)
            except grpc.RpcError as e:
                codes.append(e.code())
    return codes


def _http_status(host, port, headers):
    import urllib.error
    import urllib.request

    try:
        return urllib.request.urlopen(urllib.request.Request(f"http://{host}:{port}/",
                                                             headers=headers), timeout=5).status
    except urllib.error.HTTPError as e:
        return e.code


def test_the_local_ray_listens_on_loopback_only_and_wants_the_token():
    import grpc

    assert {node["NodeManagerAddress"] for node in ray.nodes()} == {"127.0.0.1"}
    assert ray.get_runtime_context().gcs_address.startswith("127.0.0.1:")
    sockets = _listening_sockets_of_this_process_tree()
    # GCS, raylet (node and object manager), this driver, the workers, the agents.
    assert len(sockets) >= 5, sockets
    exposed = [(str(addr), port, open(f"/proc/{pid}/cmdline").read().replace("\0", " ")[:80])
               for addr, port, pid in sockets if not addr.is_loopback
               and not (addr.version == 6 and addr.ipv4_mapped and addr.ipv4_mapped.is_loopback)]
    assert exposed == []
    # And a local caller without the token is refused by every server it reaches.
    token = os.environ["RAY_AUTH_TOKEN"]
    assert len(token) == 64
    for addr, port, pid in sockets:
        where = (str(addr), port, open(f"/proc/{pid}/cmdline").read().replace("\0", " ")[:80])
        host = "[::1]" if addr.version == 6 and not addr.ipv4_mapped else "127.0.0.1"
        if _speaks_http(host, port):
            assert _http_status(host, port, {}) == 401, where
            assert _http_status(host, port, {"Authorization": "Bearer " + token}) != 401, where
            continue
        without = _grpc_codes(host, port, None)
        with_token = _grpc_codes(host, port, [("authorization", "Bearer " + token)])
        refused = [i for i, c in enumerate(without) if c == grpc.StatusCode.UNAUTHENTICATED]
        assert refused, (where, without)
        assert all(c in (grpc.StatusCode.UNAUTHENTICATED, grpc.StatusCode.UNIMPLEMENTED)
                   for c in without), (where, without)
        for i in refused:
            assert with_token[i] != grpc.StatusCode.UNAUTHENTICATED, (where, PROBES[i])


def _speaks_http(host, port):
    """True for an HTTP/1 server (Ray's metrics and agents), False for gRPC (HTTP/2 only: it
    answers an HTTP/1 request with a non-HTTP/1 reply or closes)."""
    import socket

    with socket.create_connection((host.strip("[]"), port), timeout=5) as s:
        s.sendall(b"GET / HTTP/1.0\r\nHost: x\r\n\r\n")
        try:
            return s.recv(8).startswith(b"HTTP/1.")
        except OSError:
            return False
