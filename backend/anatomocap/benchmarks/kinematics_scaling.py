"""The expected error of scaling from the dynamic trial: joint angles of a walk scaled from the walk itself
(``dynamic-trial``, :func:`anatomocap.pipeline.kinematics.opensim_tools.scale_model_from_trial`) against the
same markers scaled from the session's static trial (``static-trial``), same model, marker set and IK.

Scene: the RRIS walking recording and its static trial (``rris-walking.tsv``, ``rris-static.tsv``), SIMULATED
(8-camera ring, default corruption): the video path (wild keypoints → strategic triangulation → OpenCap's
augmenter, ``lstm`` set) and anatomical markers (strategic triangulation of anatomical detections, ``rris40``
set). Per coordinate: RMSE and mean offset (dynamic − static, degrees), the RMSE left after removing the
offset, and each scaling's mean RMSE against marker-based IK of the recording (static-scaled).

Run: ``python -m anatomocap.benchmarks.kinematics_scaling [--seed 0] [--record]``; ``--record`` rewrites the
``kinematics-scaling`` section of ``docs/benchmarks.md`` and the figures the kinematics summary quotes as the
choice's expected error (``pipeline/kinematics/data/dynamic_scaling_error.json``).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

from anatomocap.benchmarks.accuracy import shared_data_dir
from anatomocap.benchmarks.kinematics import COORDINATES, SUBJECT, _augmented, _markerless
from anatomocap.benchmarks.record import machine_description, record_data_file, record_section, seeded_main, today
from anatomocap.core.kinematics import coordinate_summary
from anatomocap.pipeline.kinematics.run import reference_from_markers, run_kinematics

#: Where the recorded figures live (read by ``pipeline.kinematics.run``).
ERROR_FILE = ("anatomocap.pipeline.kinematics", "data/dynamic_scaling_error.json")


def _compare(walk, static, marker_set: str, reference, work: Path) -> dict:
    """Static-trial and dynamic-trial scaling of ``walk``: per coordinate RMSE, offset and spread of
    dynamic − static, and each one's RMSE against ``reference``."""
    runs = {}
    for label, static_trial in (("static", static), ("dynamic", None)):
        (work / label).mkdir(parents=True)
        runs[label] = run_kinematics(walk, SUBJECT, static=static_trial, marker_set=marker_set,
                                     reference=reference, work=work / label)
    assert runs["dynamic"].summary["static"]["source"] == "dynamic-trial"
    versus = coordinate_summary(runs["dynamic"].ik.angles, runs["static"].ik.angles)
    dynamic, static_angles = runs["dynamic"].ik.angles, runs["static"].ik.angles
    rows = {}
    for name in COORDINATES:
        diff = dynamic.column(name) - static_angles.column(name)
        rows[name] = {"rmse_deg": versus[name]["rmse_deg"], "bias_deg": versus[name]["bias_deg"],
                      "sd_deg": round(float(np.std(diff)), 4),
                      "static_vs_reference_deg": runs["static"].summary["coordinates"][name]["rmse_deg"],
                      "dynamic_vs_reference_deg": runs["dynamic"].summary["coordinates"][name]["rmse_deg"]}
    return {"coordinates": rows, "scales": {m: v["scale"] for m, v in
                                            runs["dynamic"].summary["static"]["segments"].items()},
            "frames_used": runs["dynamic"].summary["static"]["frames_used"], "frames": dynamic.values.shape[0],
            "placement": {side: f"frame {v['frame']}" for side, v in
                          (runs["dynamic"].summary["static"]["placement"] or {}).items()}}


def _mean(rows: dict, key: str) -> float:
    return float(np.mean([rows[n][key] for n in COORDINATES]))


def run(seed: int = 0, record: bool = False) -> dict:
    data = shared_data_dir()
    walking, static_trial = data / "mocap" / "rris-walking.tsv", data / "mocap" / "rris-static.tsv"
    results = {}
    with tempfile.TemporaryDirectory() as scratch:
        work = Path(scratch)
        walk, walk_truth = _markerless(walking, seed, "strategic")
        static, static_truth = _markerless(static_trial, seed, "strategic")
        (work / "ref").mkdir()
        reference, _ = reference_from_markers(walk_truth, SUBJECT, static=static_truth, work=work / "ref")
        results["lstm"] = _compare(_augmented(walking, seed, "strategic"), _augmented(static_trial, seed, "strategic"),
                                   "lstm", reference, work / "lstm")
        results["rris40"] = _compare(walk, static, "rris40", reference, work / "rris40")
    labels = {"lstm": "video path (augmented, OpenCap LSTM set)", "rris40": "anatomical markers (RRIS40 set)"}
    table = ["| coordinate | " + " | ".join(f"{labels[k]}: RMSE (°) | offset (°) | SD (°)" for k in labels) + " |",
             "|---|" + "---|---|---|" * len(labels)]
    for name in COORDINATES:
        cells = []
        for key in labels:
            row = results[key]["coordinates"][name]
            cells.append(f"{row['rmse_deg']:.2f} | {row['bias_deg']:+.2f} | {row['sd_deg']:.2f}")
        table.append(f"| {name} | " + " | ".join(cells) + " |")
    means = [(_mean(results[k]["coordinates"], "rmse_deg"), _mean(results[k]["coordinates"], "sd_deg")) for k in labels]
    table.append("| **mean** | " + " | ".join(f"**{rmse:.2f}** | | **{sd:.2f}**" for rmse, sd in means) + " |")
    against = "; ".join(
        f"{labels[k]}: static-trial scaling {_mean(results[k]['coordinates'], 'static_vs_reference_deg'):.2f}°, "
        f"dynamic-trial scaling {_mean(results[k]['coordinates'], 'dynamic_vs_reference_deg'):.2f}°" for k in labels)
    placements = "; ".join(f"{k}: right {results[k]['placement']['right']}, left {results[k]['placement']['left']}"
                           for k in labels)
    scales = "; ".join(f"{k}: " + ", ".join(f"{m} {s}" for m, s in results[k]["scales"].items()) for k in labels)
    lines = [
        "## Kinematics without a static trial: scaling from the dynamic trial",
        "",
        f"`python -m anatomocap.benchmarks.kinematics_scaling --seed {seed} --record` on {today()}, "
        f"{machine_description()}, load average {os.getloadavg()[0]:.1f} (a machine shared with other engineers; "
        "no timings here). SIMULATED scene of real motion: `rris-walking.tsv` and `rris-static.tsv` projected "
        f"into an 8-camera ring with the default corruption, seed {seed}. Each path's markers of the walk "
        "scaled twice, the same model, marker set and IK: from the static trial (`static-trial`: ScaleTool "
        "measurements + MarkerPlacer) and from the walk itself (`dynamic-trial`: the same measurements on the "
        "walk's segment lengths — the interquartile mean over its frames without the fastest 10 % — as a "
        f"manual scale set ({results['lstm']['frames_used']} of {results['lstm']['frames']} frames), then the "
        "MarkerPlacer once per leg on a 9-frame window around that leg's most upright frame — the straightest "
        "knee (IK with the generic marker places) among the 30 % of frames in which its foot moves slowest — "
        "with that leg's hip flexion, knee and ankle held at 0°; the leg's markers from its own placement, the "
        f"pelvis and trunk markers the mean of both; frames used: {placements}). Per coordinate: dynamic − "
        "static over all frames, RMSE, mean offset and the SD about the "
        "offset (what is left once the offset is removed).",
        "",
        *table,
        "",
        f"Against marker-based IK of the recording (mean RMSE of these 13 coordinates): {against}. Scale "
        f"factors from the walk: {scales}.",
        "",
        "What it means: the segment lengths a walk gives are close to the static trial's, so the shape of the "
        "curves is kept (the SD column); what a walk cannot give is the neutral pose that places the markers. "
        "Without any placement (the markers at the generic marker set's places) the video path read 9.01° "
        "against marker-based IK with knee offsets +23.7 / +21.4° (2026-12-24); a leg's mid-stance, held at "
        "0°, stands in for the static trial's neutral. The remaining offsets are that frame's true angles "
        "(≈ 2–5° of knee flexion and hip flexion at mid-stance) and the augmenter's pose-dependent error. "
        "The summary of a trial scaled this way "
        "says so (`static.source` `dynamic-trial`, `static.description`, `static.placement`) and quotes this "
        "table as "
        "`static.expected_error` (from `pipeline/kinematics/data/dynamic_scaling_error.json`).",
    ]
    text = "\n".join(lines)
    print(text)
    if record:
        record_section("kinematics-scaling", text)
        document = {"source": f"docs/benchmarks.md, 'Kinematics without a static trial' ({today()}): SIMULATED "
                              f"RRIS walk, seed {seed}, scaled from the walk against scaled from its static trial",
                    "marker_sets": {k: {"mean_rmse_deg": round(_mean(v["coordinates"], "rmse_deg"), 2),
                                        "per_coordinate": {n: {"rmse_deg": round(r["rmse_deg"], 2),
                                                               "bias_deg": round(r["bias_deg"], 2)}
                                                           for n, r in v["coordinates"].items()}}
                                    for k, v in results.items()}}
        record_data_file(ERROR_FILE, document)
    return results


def main() -> None:
    seeded_main(__doc__.splitlines()[0], run)


if __name__ == "__main__":
    main()
