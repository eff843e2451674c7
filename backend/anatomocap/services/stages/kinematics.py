"""The ``kinematics`` stage: OpenSim scaling and IK of a trial's virtual markers, with the gait report.

Inputs: the trial's markers (the triangulate stage's output), the subject's height and mass (the subject
record; part of the stage's key, so a corrected record gives new outputs), and what the model is scaled from,
the first that exists of: the markers of the latest processed trial of kind ``static`` in the same session,
the stillest standing window of the trial itself, the trial itself (segment lengths over its confident frames,
as Pose2Sim scales; ``static.source`` and ``static.description`` in the summary say which, and for the last
``static.expected_error`` its measured error). Outputs: ``kinematics`` (the summary JSON of
``anatomocap.pipeline.kinematics.run``), ``kinematics_mot`` (``ik.mot``), ``kinematics_trc`` (``ik.trc``, the markers IK
solved, turned to face the model's forward axis), ``kinematics_osim`` (the scaled model),
``kinematics_gait`` (``gait.json``) and PNG plots ``kinematics_plot_angles``, ``kinematics_plot_gait_curves``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from anatomocap.core.kinematics import KinematicsConfig, Subject
from anatomocap.db.models import Trial
from anatomocap.services.stages import base
from anatomocap.services.stages.base import MARKERS, read_markers
from anatomocap.services.storage import Storage

STATIC_MARKERS = "static_markers"
SUMMARY, MOT, OSIM, GAIT = "kinematics", "kinematics_mot", "kinematics_osim", "kinematics_gait"
TRC = "kinematics_trc"
PLOT_PREFIX = "kinematics_plot_"
MEDIA = {SUMMARY: "application/json", GAIT: "application/json", MOT: "text/plain; charset=utf-8",
         TRC: "text/plain; charset=utf-8", OSIM: "application/xml"}


def _config(job_config: dict[str, Any], inputs: base.StageInputs) -> dict[str, Any]:
    """The job's kinematics parameters and the subject's height, mass and static trial (part of the key, so a
    corrected record gives new outputs)."""
    subject = inputs.db.get_one(Trial, inputs.job.trial_id).session.subject
    static = inputs.static_markers
    return {"kinematics": job_config.get("kinematics", {}),
            "subject": {"height_m": subject.height_m, "mass_kg": subject.mass_kg,
                        "static_trial_id": None if static is None else static.trial_id}}


def _inputs(inputs: base.StageInputs) -> dict[str, base.InputFile]:
    """The trial's markers and, when there is one, the static trial's."""
    files = {MARKERS: inputs.earlier(MARKERS)}
    static = inputs.static_markers
    if static is not None:
        files[STATIC_MARKERS] = base.InputFile(static.path, static.checksum, dict(static.meta))
    return files


def _compute(plan: base.StagePlan, storage: Storage, progress: base.Progress, folder: Path) -> list[base.OutputFile]:
    """Run scaling, IK and the report (``pipeline.kinematics.run``) and list the output files."""
    from anatomocap.pipeline.kinematics.run import run_kinematics, write_kinematics

    subject = Subject(plan.config["subject"]["height_m"], plan.config["subject"]["mass_kg"])
    config = {k: v for k, v in plan.config["kinematics"].items() if k != "marker_set"}
    markers, _ = read_markers(storage, plan.files[MARKERS])
    static = read_markers(storage, plan.files[STATIC_MARKERS])[0] if STATIC_MARKERS in plan.files else None
    progress(0.1)
    work = folder / "opensim"
    work.mkdir(parents=True, exist_ok=True)
    result = run_kinematics(markers, subject, static=static, config=KinematicsConfig(**config),
                            marker_set=plan.config["kinematics"].get("marker_set", "auto"), work=work)
    result.summary["static"]["trial_id"] = plan.config["subject"]["static_trial_id"]
    paths = write_kinematics(result, folder / "out")
    progress(1.0)
    meta = {"simulated": result.summary["simulated"], "marker_set": result.summary["marker_set"]}
    kinds = {"summary": SUMMARY, "ik_mot": MOT, "ik_trc": TRC, "scaled_osim": OSIM, "gait": GAIT}
    outputs = [base.OutputFile(kinds[k], p, MEDIA[kinds[k]], meta) for k, p in paths.items() if k in kinds]
    outputs += [base.OutputFile(PLOT_PREFIX + k.removeprefix("plot_"), p, "image/png", {**meta, "plot": True})
                for k, p in paths.items() if k.startswith("plot_")]
    return outputs


STAGE = base.Stage("kinematics", requires=("augment",), weight=3.0, config=_config, inputs=_inputs, compute=_compute)
