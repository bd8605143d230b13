"""Seeing a run: the trace files the replay needs, view.html, the sweep's
kept traces and the MCAP export; then the page itself in headless Chromium
(Playwright driving Debian's chromium, no browser download)."""

import csv
import json
import os
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

import manet_sim
from manet_sim.report import write_run
from manet_sim.view import page_data, plans_by_robot, write_view
from test_sweep import REDUCED, cli, records, sweep_file

ROOT = Path(__file__).resolve().parents[1]

SCENARIO_1 = ROOT / "scenarios" / "paper-4-robots.yaml"


@pytest.fixture(scope="module")
def run_1(tmp_path_factory):
    out = tmp_path_factory.mktemp("scenario-1")
    result = manet_sim.simulate(manet_sim.load_scenario(SCENARIO_1))
    write_run(result, out)
    write_view(out)
    return out, result


def rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_plans_csv_holds_each_rounds_plan_exactly(run_1):
    out, result = run_1
    trace = result.trace
    plans = plans_by_robot(out / "plans.csv", [str(i) for i in trace.ids])
    assert [len(p) for p in plans] == [sum(r[0] == i for r in trace.rounds.rows)
                                      for i in range(len(trace.ids))]
    for i, robot_plans in enumerate(plans):
        for (breaks, coefs, k), (_, k2, traj) in zip(
                robot_plans, sorted((r for r in trace.rounds.plans if r[0] == i),
                                    key=lambda r: (r[2].t_start, r[1]))):
            assert k == k2
            assert np.array_equal(breaks, traj.breaks) and np.array_equal(coefs, traj.coefs)


def test_rounds_and_messages_name_the_robots_and_payloads(run_1):
    out, _ = run_1
    rounds = rows(out / "rounds.csv")
    ids = {"1", "2", "3", "4"}
    for r in rounds:
        for col in ("waited_ids", "missing_ids", "avoided_ids", "near_ids"):
            assert set(r[col].split()) <= ids - {r["robot"]}
        assert bool(r["waited_ids"]) == (int(r["waited"]) > 0)
        assert set(r["missing_ids"].split()) <= set(r["waited_ids"].split())
        assert len(r["avoided_ids"].split()) >= int(r["avoid"])
    assert any(r["near_ids"] for r in rounds) and any(r["avoided_ids"] for r in rounds)
    msgs = rows(out / "messages.csv")
    syncs = [m for m in msgs if m["kind"] == "SYNC"]
    plans = [m for m in msgs if m["kind"] == "PLAN"]
    assert syncs and all(m["term"] and m["update"] and m["layer"] and not m["round"] for m in syncs)
    assert plans and all(m["round"] and not m["term"] for m in plans)


def test_view_html_is_one_small_self_contained_file_with_the_run_in_it(run_1):
    out, result = run_1
    html = (out / "view.html").read_text(encoding="utf-8")
    assert len(html.encode()) <= 1_000_000
    assert not re.search(r"https?://|<script[^>]+src=|<link[^>]+href=|@import", html)
    blob = re.search(r'<script id="run-data" type="application/json">(.*?)</script>', html,
                     re.S).group(1)
    data = json.loads(blob.replace("<\\/", "</"))
    assert data == page_data(out)
    import base64
    pos = np.frombuffer(base64.b64decode(data["pos"]), "<f4").reshape(result.trace.pos.shape)
    assert np.allclose(pos, result.trace.pos, atol=1e-5)


def test_the_cli_writes_the_view_with_a_run_and_refuses_a_folder_that_is_no_run(tmp_path):
    out = tmp_path / "run"
    proc = cli("run", SCENARIO_1, "--out", out, "--no-plots", "--view", "--set", "time.t_max=3")
    assert proc.returncode == 0, proc.stderr
    assert (out / "view.html").is_file()
    proc = cli("view", tmp_path)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert str(tmp_path) in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_a_sweep_keeps_the_failed_runs_folders_and_they_can_be_viewed(tmp_path):
    path = sweep_file(tmp_path, REDUCED)
    out = tmp_path / "out"
    proc = cli("sweep", path, "--out", out, "--workers", 2, "--keep-traces", "failed")
    assert proc.returncode == 0, proc.stderr
    got, _ = records(out)
    failed = {k for k, r in got.items()
              if not r["summary"]["feasible"] or r["summary"]["collisions"]}
    assert failed and failed != set(got)  # direct collides here, collision-only does not
    assert {k for k, r in got.items() if "trace" in r} == failed
    assert {p.name for p in (out / "traces").iterdir()} == failed
    one = out / got[sorted(failed)[0]]["trace"]
    assert (one / "summary.json").is_file()
    assert cli("view", one).returncode == 0 and (one / "view.html").is_file()


def test_the_mcap_export_reads_back_with_foxglove_schemas(run_1, tmp_path):
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory
    out, result = run_1
    target = tmp_path / "run.mcap"
    proc = cli("export", out, "--mcap", target)
    assert proc.returncode == 0, proc.stderr
    trace = result.trace
    counts, routing, scene = {}, [], []
    with open(target, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        schemas = {c.topic: (summary.schemas[c.schema_id].name, c.message_encoding)
                   for c in summary.channels.values()}
        for schema, channel, message in reader.iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.topic == "/routing":
                routing.append(json.loads(message.data))
        for schema, channel, message, decoded in reader.iter_decoded_messages(topics=["/scene"]):
            scene.append((message.log_time, decoded))
            if len(scene) == 40:
                break
    assert schemas["/scene"] == ("foxglove.SceneUpdate", "protobuf")
    assert schemas["/goals"] == ("foxglove.SceneUpdate", "protobuf")
    assert schemas["/routing"][1] == schemas["/rounds"][1] == "json"
    assert counts["/scene"] == counts["/routing"] == len(trace.t)
    assert counts["/rounds"] == len(trace.rounds.rows)
    for k, r in enumerate(routing[::25]):
        kk = 25 * k
        assert [x["layer"] for x in r["robots"]] == [None if v < 0 else int(v)
                                                    for v in trace.layer[kk]]
    for log_time, update in scene:
        k = int(np.argmin(np.abs(trace.t - log_time / 1e9)))
        robots = {e.id: e for e in update.entities if e.id.startswith("robot/")}
        for i, rid in enumerate(trace.ids):
            p = robots[f"robot/{rid}"].spheres[0].pose.position
            # trajectories.csv, which the export reads, has 6 decimals
            assert abs(p.x - trace.pos[k, i, 0]) < 1e-6 and abs(p.y - trace.pos[k, i, 1]) < 1e-6
        assert {"links", "access", "plans"} <= {e.id for e in update.entities}


# --- in a real browser ----------------------------------------------------------------

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
NEEDED = os.environ.get("MANET_SIM_BROWSER_TESTS") == "1"  # set by .ci/run: never skipped there


def browser():
    if CHROMIUM is None:
        if NEEDED:
            pytest.fail("chromium is not installed (apt-get install -y chromium)")
        pytest.skip("chromium is not installed (apt-get install -y chromium)")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        if NEEDED:
            pytest.fail("playwright is not installed (pip install -e '.[test]')")
        pytest.skip("playwright is not installed")
    return sync_playwright, CHROMIUM


CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run",
                 "--disable-quic"]


@pytest.fixture(scope="module")
def page_of_run_1(run_1):
    sync_playwright, path = browser()
    out, result = run_1
    with sync_playwright() as p:
        chrome = p.chromium.launch(executable_path=path, args=CHROMIUM_ARGS)
        page = chrome.new_page(viewport={"width": 1280, "height": 860})
        problems = []
        page.on("console", lambda m: problems.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: problems.append(str(e)))
        page.on("request", lambda r: problems.append(f"request {r.url}")
                if not r.url.startswith(("file:", "data:")) else None)
        page.goto((out / "view.html").as_uri())
        page.wait_for_function("window.viewer !== undefined")
        yield page, problems, result
        chrome.close()


def test_the_page_opens_with_no_console_error_and_no_network(page_of_run_1):
    page, problems, _ = page_of_run_1
    assert page.locator("#summary").inner_text().count("feasible") == 1
    assert problems == []


def test_at_five_seconds_the_page_shows_the_robots_where_trajectories_csv_has_them(page_of_run_1):
    page, problems, result = page_of_run_1
    page.locator("#time").fill("5")
    assert abs(page.evaluate("viewer.time()") - 5.0) < 1e-9
    assert page.locator("#clock").inner_text() == "t = 5.00 s"
    shown = json.loads(page.locator("#positions").text_content())
    trace = result.trace
    k = int(np.argmin(np.abs(trace.t - 5.0)))
    assert abs(trace.t[k] - 5.0) < 1e-9
    for i, rid in enumerate(trace.ids):
        assert np.allclose(shown[str(rid)], trace.pos[k, i], atol=1e-5)
    assert problems == []


def test_clicking_a_robot_shows_its_routing_and_its_round(page_of_run_1):
    page, problems, result = page_of_run_1
    page.locator("#time").fill("5")
    x, y = page.evaluate("viewer.screenOf('2')")
    page.mouse.click(x, y)
    assert page.evaluate("viewer.selected()") == "2"
    panel = page.locator("#robot-panel")
    trace = result.trace
    k = int(np.argmin(np.abs(trace.t - 5.0)))
    i = list(trace.ids).index(2)
    assert panel.locator('[data-key="robot"]').inner_text() == "2"
    assert panel.locator('[data-key="layer"]').inner_text() == str(int(trace.layer[k, i]))
    assert panel.locator('[data-key="access robot"]').inner_text() == \
        str(trace.ids[int(trace.access[k, i])])
    row = [r for r in trace.rounds.rows if r[0] == i and r[2] <= 5.0][-1]
    assert panel.locator('[data-key="status"]').inner_text() == row[4]
    assert panel.locator('[data-key="round"]').inner_text().startswith(f"{row[1]} at")
    assert problems == []


def test_the_map_is_drawn(page_of_run_1, tmp_path):
    from matplotlib.image import imread
    page, problems, _ = page_of_run_1
    shot = tmp_path / "map.png"
    page.locator("#map").screenshot(path=str(shot))
    pixels = imread(shot)[..., :3]
    colours = {tuple(c) for c in (pixels.reshape(-1, 3) * 255).astype(int)[::7]}
    assert pixels.std() > 0.01 and len(colours) > 20  # discs, links, ids: not one flat colour
    assert problems == []
