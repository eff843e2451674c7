"""The ``kinematics`` stage: OpenSim scaling and IK of a trial's virtual markers, with the gait report.

Inputs: the trial's markers (the triangulate stage's output), the subject's height and mass (the subject
record; part of the stage's key, so a corrected record gives new outputs), and the static pose: the markers
of the latest processed trial of kind ``static`` in the same session, else the stillest standing window of the
trial itself (``static.source`` in the summary says which). Outputs: ``kinematics`` (the summary JSON of
``anatomocap.kinematics.run``), ``kinematics_mot`` (``ik.mot``), ``kinematics_osim`` (the scaled model),
``kinematics_gait`` (``gait.json``) and PNG plots ``kinematics_plot_angles``, ``kinematics_plot_gait_curves``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from anatomocap.core.kinematics import KinematicsConfig, Subject
from anatomocap.db.enums import TrialKind
from anatomocap.db.models import Artifact, Job, Trial
from anatomocap.services.storage import Storage

STAGE = "kinematics"
STATIC_MARKERS = "static_markers"
SUMMARY, MOT, OSIM, GAIT = "kinematics", "kinematics_mot", "kinematics_osim", "kinematics_gait"
PLOT_PREFIX = "kinematics_plot_"
MEDIA = {SUMMARY: "application/json", GAIT: "application/json", MOT: "text/plain; charset=utf-8",
         OSIM: "application/xml"}


def kinematics_inputs(db: Session, job: Job) -> tuple[dict[str, Any], dict[str, Any]]:
    """({``static_markers``: the static trial's markers, when there is one}, {height_m, mass_kg,
    static_trial_id}) for the job's trial."""
    from anatomocap.services.processing import MARKERS, InputFile

    trial = db.get_one(Trial, job.trial_id)
    subject = trial.session.subject
    static = db.scalar(select(Artifact).join(Trial, Artifact.trial_id == Trial.id).where(
        Trial.session_id == trial.session_id, Trial.kind == TrialKind.static, Trial.id != trial.id,
        Artifact.stage == "triangulate", Artifact.kind == MARKERS).order_by(Artifact.id.desc()).limit(1))
    files = {} if static is None else {STATIC_MARKERS: InputFile(static.path, static.checksum, dict(static.meta))}
    return files, {"height_m": subject.height_m, "mass_kg": subject.mass_kg,
                   "static_trial_id": None if static is None else static.trial_id}


def compute_kinematics(plan, storage: Storage, progress, folder: Path) -> list:
    """Run scaling, IK and the report (``anatomocap.kinematics.run``) and list the output files."""
    from anatomocap.kinematics.run import run_kinematics, write_kinematics
    from anatomocap.services.processing import MARKERS, OutputFile, _read_markers

    subject = Subject(plan.config["subject"]["height_m"], plan.config["subject"]["mass_kg"])
    config = {k: v for k, v in plan.config["kinematics"].items() if k != "marker_set"}
    markers, _ = _read_markers(storage, plan.files[MARKERS])
    static = (_read_markers(storage, plan.files[STATIC_MARKERS])[0] if STATIC_MARKERS in plan.files else None)
    progress(0.1)
    work = folder / "opensim"
    work.mkdir(parents=True, exist_ok=True)
    result = run_kinematics(markers, subject, static=static, config=KinematicsConfig(**config),
                            marker_set=plan.config["kinematics"].get("marker_set", "auto"), work=work)
    result.summary["static"]["trial_id"] = plan.config["subject"]["static_trial_id"]
    paths = write_kinematics(result, folder / "out")
    progress(1.0)
    meta = {"simulated": result.summary["simulated"], "marker_set": result.summary["marker_set"]}
    kinds = {"summary": SUMMARY, "ik_mot": MOT, "scaled_osim": OSIM, "gait": GAIT}
    outputs = [OutputFile(kinds[k], p, MEDIA[kinds[k]], meta) for k, p in paths.items() if k in kinds]
    outputs += [OutputFile(PLOT_PREFIX + k.removeprefix("plot_"), p, "image/png", {**meta, "plot": True})
                for k, p in paths.items() if k.startswith("plot_")]
    return outputs
