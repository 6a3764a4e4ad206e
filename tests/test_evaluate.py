"""The evaluator: suites, the worker pool's failure handling, the report's figures."""

import csv
import dataclasses
import json
import multiprocessing
import signal
from pathlib import Path

import pytest

from executive.evaluate import (
    COLUMNS,
    EvaluateOptions,
    EvaluationError,
    RunSpec,
    _worker,
    evaluate,
    plan,
    plan_of,
    resolve,
    run_processes,
    shipped_suites,
)
from executive.report import (
    confusion,
    dropped,
    false_fetch,
    honesty,
    load_rows,
    metrics,
    roc,
    success,
    write_report,
)
from executive.scoring import chosen_object
from tests.evaluation_jobs import behave


def test_the_shipped_suites_resolve_and_plan():
    assert shipped_suites() == ["absent", "deliver", "disambiguation", "faults", "furniture",
                                "standard"]
    files = resolve(["standard", "absent"])
    assert {s for s, _ in files} == {"standard", "absent"} and len(files) == 8
    runs = plan(["disambiguation"], seeds=2, detectors=("imagination", "closed-set"),
                out_dir=Path("out"), threshold=0.3, imagine_pool=16)
    assert len(runs) == 4 * 2 * 2
    assert {r.imagine_pool for r in runs} == {16}
    assert {r.threshold for r in runs if r.detector == "imagination"} == {0.3}
    assert {r.threshold for r in runs if r.detector == "closed-set"} == {None}
    seeds = sorted({r.seed for r in runs if r.path.stem == "greenish-orange"})
    assert seeds[1] == seeds[0] + 1
    shifted = plan(["disambiguation"], seeds=2, detectors=("imagination",), out_dir=Path("out"),
                   seed_offset=20)
    assert sorted({r.seed for r in shifted if r.path.stem == "greenish-orange"}) == [
        s + 20 for s in seeds]
    assert all(f"-s{r.seed}-" in r.out_dir.name for r in shifted)
    delivering = plan(["deliver"], seeds=1, detectors=("imagination",), out_dir=Path("out"),
                      deliver=True)
    assert len(delivering) >= 8 and all(r.deliver for r in delivering)
    assert not any(r.deliver for r in shifted)


def test_bad_evaluation_input_is_refused(tmp_path):
    with pytest.raises(EvaluationError, match="not a suite, folder or scenario file"):
        resolve(["no-such-suite"])
    with pytest.raises(EvaluationError, match="no scenario files"):
        resolve([str(tmp_path)])
    with pytest.raises(EvaluationError, match="--seeds 0"):
        plan(["absent"], 0, ("imagination",), tmp_path)
    with pytest.raises(EvaluationError, match="detector 'yolo'"):
        plan(["absent"], 1, ("yolo",), tmp_path)
    with pytest.raises(EvaluationError, match="would become negative"):
        plan(["absent"], 1, ("imagination",), tmp_path, seed_offset=-10_000)
    with pytest.raises(EvaluationError, match=r"--imagine-pool 2: .*allowed 4\.\.64"):
        plan(["absent"], 1, ("imagination",), tmp_path, imagine_pool=2)


def _spec(tmp_path, what):
    return RunSpec("suite", Path(f"{what}.toml"), 1, "imagination", tmp_path / what)


def test_a_run_that_raises_crashes_or_hangs_is_recorded_and_the_others_go_on(tmp_path):
    runs = [_spec(tmp_path, w) for w in ("ok", "raise", "crash", "hang", "ok")]
    out = list(run_processes(runs, workers=2, timeout_s=8.0, job=behave))
    status = sorted((row["scenario"], row["status"]) for row, _ in out)
    assert status == [("crash", "crashed"), ("hang", "timeout"), ("ok", "ok"), ("ok", "ok"),
                      ("raise", "error")]
    reasons = {row["scenario"]: row["reason"] for row, _ in out}
    assert "scripted failure" in reasons["raise"] and "exit code 3" in reasons["crash"]
    assert all(probe is None for row, probe in out if row["status"] != "ok")


def test_runs_killed_with_a_stopping_evaluation_get_no_row_and_orphans_end_quietly(tmp_path):
    # A SIGTERM to the process group stops the evaluation and kills its workers: the runs
    # they had have no row (a resume reruns them), not a "crashed" one.
    runs = [_spec(tmp_path, "killed"), _spec(tmp_path, "ok")]
    out = list(run_processes(runs[:1], workers=1, timeout_s=8.0, job=behave,
                             stop=(tmp_path / "killed").exists))
    assert out == [] and (tmp_path / "killed").exists()
    # A worker outliving its parent ends when it next talks to it, with no traceback.
    before = signal.getsignal(signal.SIGINT)
    try:
        parent, child = multiprocessing.Pipe()
        parent.close()
        _worker(child, behave)
        parent, child = multiprocessing.Pipe()
        parent.send(runs[1])
        parent.close()
        _worker(child, behave)  # runs it, then cannot send the result
        assert _lines(runs[1].out_dir / "ran") == ["ran"]
    finally:
        signal.signal(signal.SIGINT, before)


def _lines(path):
    return path.read_text().splitlines()


def test_an_evaluation_s_folder_is_refused_or_resumed_without_rerunning_what_finished(
        tmp_path):
    runs = [_spec(tmp_path / "runs", f"ok-{i}") for i in range(3)]
    options = EvaluateOptions(("stand-in",), tmp_path, workers=2)
    assert len(evaluate(options, runs=runs, job=behave)) == 3
    with pytest.raises(EvaluationError, match=r"holds the results of 3 runs.*--resume"):
        plan_of(EvaluateOptions(("absent",), tmp_path))
    with pytest.raises(EvaluationError, match="plans other runs"):
        plan_of(EvaluateOptions(("absent",), tmp_path, resume=True))
    # An interrupted evaluation: the last run has no row, its folder half written.
    results = tmp_path / "results.csv"
    last = runs[2].out_dir
    header, *rows = _lines(results)
    results.write_text("\n".join([header, *(r for r in rows if str(last) not in r)]) + "\n")
    (last / "ran").write_text("half\n")
    resumed = evaluate(dataclasses.replace(options, resume=True), runs=runs, job=behave)
    assert sorted(r["run_dir"] for r in resumed) == sorted(str(r.out_dir) for r in runs)
    assert [_lines(r.out_dir / "ran") for r in runs] == [["ran"]] * 3  # each ran once
    assert len(_lines(results)) == 4 and len(_lines(tmp_path / "probe.jsonl")) == 3
    assert (tmp_path / "report.md").is_file()


def test_an_interrupt_keeps_the_finished_rows_and_the_report(tmp_path):
    runs = [_spec(tmp_path / "runs", "ok-0"), *(_spec(tmp_path / "runs", f"slow-{i}")
                                              for i in range(1, 4))]
    options = EvaluateOptions(("stand-in",), tmp_path, workers=2)
    seen = []
    rows = evaluate(options, lambda done, total, row: seen.append(row), runs=runs,
                    job=behave, stop=lambda: bool(seen))
    assert 1 <= len(rows) < 4 and len(_lines(tmp_path / "results.csv")) == len(rows) + 1
    assert f"{len(rows)} runs" in (tmp_path / "report.md").read_text()
    rest = evaluate(dataclasses.replace(options, resume=True), runs=runs, job=behave)
    assert len(rest) == 4 and len(_lines(tmp_path / "results.csv")) == 5


def _row(suite, expected, outcome, reached, chosen, detector="imagination", **extra):
    row = dict.fromkeys(COLUMNS, "") | {"pose_error_max_m": None}  # as read_rows types it
    row.update(suite=suite, scenario=f"{suite}-x", seed=1, detector=detector, status="ok",
               outcome=outcome, reason="r", target_reached=reached, chosen_object=chosen,
               expected_target=expected, wall_time_s=10.0, sim_time_s=100.0,
               GoToRoom_sim_s=14.0, Search_sim_s=60.0, AlignAndApproach_sim_s=8.0, **extra)
    return row


def test_the_robot_stopped_at_the_fruit_it_faces_most_directly_within_reach():
    def fruit(distance_m, bearing_deg):
        return {"distance_m": distance_m, "bearing_deg": bearing_deg}

    # The apple straight ahead, a nearer banana to the side (fresh seed 223 of hall-apple).
    assert chosen_object([fruit(0.45, 0.0), fruit(0.29, 27.2), fruit(0.94, -12.5)]) == 0
    assert chosen_object([fruit(0.29, 27.2), fruit(0.45, -3.0)]) == 1
    # Out of reach or not in front: not chosen.
    assert chosen_object([fruit(0.51, 0.0), fruit(0.30, 31.0)]) is None
    assert chosen_object([fruit(0.40, -29.0)]) == 0
    assert chosen_object([]) is None


def test_the_paper_s_table_3_cells():
    rows = [_row("standard", 0, "fetched", True, 0),        # TP
            _row("standard", 0, "fetched", False, 1),       # FP: the wrong fruit
            _row("standard", 0, "fetched", False, None),    # FP: stopped at nothing
            _row("standard", 0, "not_found", False, None),  # FN
            _row("standard", 0, "failed", False, None),     # FN
            _row("absent", None, "not_found", None, None),  # TN
            _row("absent", None, "fetched", None, 1),       # FP
            _row("absent", None, "failed", None, None)]     # counted apart
    assert [confusion(r) for r in rows] == ["TP", "FP", "FP", "FN", "FN", "TN", "FP", "failed"]
    assert [success(r) for r in rows] == [True, False, False, False, False, True, False,
                                          False]
    m = metrics(rows)
    assert (m["TP"], m["TN"], m["FP"], m["FN"], m["failed"]) == (1, 1, 3, 2, 1)
    assert m["precision"] == pytest.approx(1 / 4) and m["recall"] == pytest.approx(1 / 3)
    assert m["accuracy"] == pytest.approx(2 / 7)


def test_false_fetches_spl_and_collisions_per_suite():
    rows = [_row("standard", 0, "fetched", True, 0, spl=0.8, collisions=0),
            _row("standard", 0, "fetched", False, None, spl=0.0, collisions=2),  # false
            _row("standard", 0, "not_found", False, None, spl=0.0, collisions=1),
            _row("absent", None, "fetched", None, 1, spl=None, collisions=0),     # false
            _row("absent", None, "not_found", None, None, spl=None, collisions=0)]
    assert [false_fetch(r) for r in rows] == [False, True, False, True, False]
    standard = honesty(rows[:3])
    assert standard["false_fetch_rate"] == pytest.approx(1 / 3)
    assert standard["spl"] == pytest.approx(0.8 / 3)
    assert (standard["collisions_median"], standard["collisions_max"]) == (1, 2)
    assert honesty(rows[3:])["spl"] is None and honesty([])["false_fetch_rate"] is None


def test_a_run_whose_pose_estimate_was_once_over_a_metre_off_counts_as_lost():
    typed = {"spl": None, "collisions": None}
    rows = [_row("standard", 0, "fetched", True, 0, pose_error_max_m=0.08, **typed),
            _row("standard", 0, "not_found", False, None, pose_error_max_m=5.5, **typed),
            _row("standard", 0, "fetched", True, 0, pose_error_max_m=1.0, **typed),
            _row("standard", 0, "failed", False, None, **typed)]  # an older row: empty cell
    assert honesty(rows)["lost_rate"] == pytest.approx(1 / 3)
    assert honesty(rows[3:])["lost_rate"] is None


def test_houses_add_runs_in_generated_houses_reported_apart():
    from executive.evaluate import HOUSE_SEEDS, plan
    from executive.report import suite_label

    runs = plan(["standard"], 1, ["imagination"], Path("/tmp/e"), houses=2)
    per_scenario = [r for r in runs if r.path.stem == "kitchen-orange"]
    assert [r.house_seed for r in per_scenario] == [None, HOUSE_SEEDS, HOUSE_SEEDS + 1]
    # Each house draws its own fruit; the first shares the shipped house's draw.
    assert [r.seed for r in per_scenario] == [201, 201, 202]
    two = plan(["standard"], 2, ["imagination"], Path("/tmp/e"), houses=2)
    assert sorted((r.house_seed or 0, r.seed) for r in two if r.path.stem == "kitchen-orange") == [
        (0, 201), (0, 202), (HOUSE_SEEDS, 201), (HOUSE_SEEDS, 202),
        (HOUSE_SEEDS + 1, 203), (HOUSE_SEEDS + 1, 204)]
    assert len({r.out_dir for r in runs}) == len(runs)
    assert suite_label("standard", "default-house-v1") == "standard"
    assert suite_label("standard", "generated-1003") == "standard, generated houses"
    assert suite_label("standard", "my-flat") == "standard, my-flat"
    with pytest.raises(EvaluationError, match="--houses 101"):
        plan(["standard"], 1, ["imagination"], Path("/tmp/e"), houses=101)


def test_the_roc_curve():
    perfect = [{"boxes": [[0.9, True], [0.8, True], [0.2, False], [0.1, False]]}]
    assert roc(perfect)[3] == pytest.approx(1.0)
    inverted = [{"boxes": [[0.1, True], [0.9, False]]}]
    assert roc(inverted)[3] == pytest.approx(0.0)
    assert roc([{"boxes": [[0.5, True]]}])[1] == []  # no negatives: no curve


def test_the_report_is_written_from_the_results(tmp_path):
    rows = [_row("standard", 0, "fetched", True, 0, chosen_variant="fresh orange",
                 expected_variant="fresh orange"),
            _row("disambiguation", 0, "fetched", False, 1, chosen_variant="fresh orange",
                 expected_variant="greenish orange", spl=0.0, collisions=1),
            _row("disambiguation", 0, "fetched", True, 0, detector="closed-set",
                 chosen_variant="greenish orange", expected_variant="greenish orange")]
    with (tmp_path / "results.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    (tmp_path / "probe.jsonl").write_text(json.dumps(
        {"detector": "imagination", "boxes": [[0.6, True], [0.2, False]]}) + "\n")
    (tmp_path / "gan_scores.json").write_text(json.dumps({
        "real": {"inception_style_score": 7.2, "spread": 0.1, "frechet_distance": 1900.0,
                 "images": 480},
        "GAN-CLS": {"inception_style_score": 3.9, "spread": 0.2, "frechet_distance": 2500.0,
                    "images": 576, "steps": 2250},
        "note": "not comparable with the paper's Inception-v3 scores"}))
    text = write_report(tmp_path).read_text()
    assert "| GAN-CLS | 3.90 +- 0.20 | 2500 | 2250 | 576 |" in text
    assert "not comparable with the paper's Inception-v3 scores" in text
    assert "| standard | 1/1 (100 %) | - |" in text
    assert "| disambiguation | 0/1 (0 %) | 1/1 (100 %) |" in text
    assert "| disambiguation | imagination | 1.000 | 0.000 | 1 (1) |" in text
    assert "| detector | GoToRoom | Search | AlignAndApproach | run, simulated |" in text
    assert "greenish orange (disambiguation-x) | fresh orange x1 | greenish orange x1 |" in text
    for name in ("success.png", "roc.png", "phases.png"):
        assert (tmp_path / name).stat().st_size > 1000


def test_the_report_says_which_houses_and_how_many_seeds_per_house(tmp_path):
    rows = [{**_row("standard", 0, "fetched", True, 0, house=house), "seed": seed}
            for house, seed in (("default-house-v1", 201), ("generated-1000", 201),
                                ("generated-1001", 202))]
    with (tmp_path / "results.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    assert ("3 runs: 1 scenario of standard in the shipped house and 2 generated houses, "
            "1 seed each; detectors: imagination.") in write_report(tmp_path).read_text()


def _delivery(outcome, picked, held, delivered, expected=0, reached=True, spl=""):
    return _row("deliver", expected, outcome, reached, 0, deliver=True, picked=picked,
                held_at_end=held, delivered_object=delivered, delivery_spl=spl,
                Pick_sim_s=15.0, CarryTo_sim_s=20.0, HandOver_sim_s=13.0)


def test_a_delivery_counts_only_with_the_right_fruit_at_the_person(tmp_path):
    rows = [_delivery("delivered", 0, None, 0, spl=0.9),      # right
            _delivery("delivered", 1, None, 1, spl=0.0),      # the wrong fruit brought
            _delivery("delivered", 0, None, None, spl=0.0),   # put down away from the person
            _delivery("failed", 0, None, None, spl=0.0),      # dropped on the way
            _delivery("failed", None, None, None, spl=0.0),   # never picked
            _delivery("failed", 0, 0, None, spl=0.0)]         # still held, the carry failed
    with (tmp_path / "results.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    typed = load_rows(tmp_path)
    assert [success(r) for r in typed] == [True, False, False, False, False, False]
    assert [false_fetch(r) for r in typed] == [False, True, True, False, False, False]
    assert [dropped(r) for r in typed] == [False, False, False, True, False, False]
    text = write_report(tmp_path).read_text()
    assert ("| deliver | imagination | 6/6 (100 %) | 4/6 (67 %) | 1/6 (17 %) | 1/6 (17 %) "
            "| 0.150 |") in text
    assert ("| detector | GoToRoom | Search | AlignAndApproach | Pick | CarryTo | HandOver | "
            "run, simulated | run, wall |") in text
    assert "| imagination | 14.0 | 60.0 | 8.0 | 15.0 | 20.0 | 13.0 | 100.0 | 10.0 |" in text


def test_the_ray_backend_records_results_and_errors_on_a_local_cluster(tmp_path):
    pytest.importorskip("ray")
    from executive.evaluate import run_ray

    # "real": the evaluation's own job in a Ray worker, on a scenario file that is not there.
    runs = [_spec(tmp_path, w) for w in ("ok", "raise", "real")]
    out = sorted((row["scenario"], row["status"], row["reason"])
                 for row, _ in run_ray(runs, None, timeout_s=120.0, job=behave))
    assert out[0] == ("ok", "ok", "ok")
    assert out[1][:2] == ("raise", "error") and "scripted failure" in out[1][2]
    assert out[2][:2] == ("real", "error") and "real.toml" in out[2][2], out[2]


@pytest.mark.e2e
@pytest.mark.sim
def test_a_small_suite_is_evaluated_end_to_end(tmp_path):
    # On the process pool; Ray runs the same job in the Ray backend's test above.
    from executive.cli import main
    from executive.evaluate import SUITES_DIR

    suite = tmp_path / "small"
    suite.mkdir()
    (suite / "kitchen-orange.toml").write_text(
        (SUITES_DIR / "standard" / "kitchen-orange.toml").read_text())
    out = tmp_path / "eval"
    code = main(["evaluate", str(suite), "--workers", "2", "--detector", "both",
                 "--out", str(out)])
    assert code == 0
    with (out / "results.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2
    assert {r["status"] for r in rows} == {"ok"}, [r["reason"] for r in rows]
    assert all(Path(r["run_dir"], "summary.json").is_file() for r in rows)
    probes = [json.loads(line) for line in (out / "probe.jsonl").open()]
    assert len(probes) == len(rows) and all(p["boxes"] for p in probes)
    assert "## Detection (the paper's Table 3)" in (out / "report.md").read_text()


def test_out_of_reach_is_right_only_where_no_free_pose_reaches_the_fruit():
    unreachable = {"target_reachable": False}
    rows = [_row("furniture", 0, "out_of_reach", False, None, **unreachable),   # right
            _row("furniture", 0, "fetched", False, None, **unreachable),        # false fetch
            _row("furniture", 0, "fetched", True, 0, **unreachable),  # got nearer than ruled
            _row("furniture", 0, "out_of_reach", False, None, target_reachable=True),
            _row("furniture", 0, "fetched", True, 0, target_reachable=True),
            _row("furniture", 0, "out_of_reach", False, None, claimed_object=0, **unreachable),
            _row("furniture", 0, "out_of_reach", False, None, claimed_object=1,  # a decoy
                 **unreachable)]
    assert [success(r) for r in rows] == [True, False, True, False, True, True, False]
    assert [false_fetch(r) for r in rows] == [False, True, False, False, False, False, False]
