"""What a process request asks for (:class:`ProcessOptions`) and the job configuration snapshot the stages
read (:func:`job_config`); each choice is parsed by ``services.choices``."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from anatomocap.core.detection import DEFAULT_FRAME_STEP
from anatomocap.core.errors import InvalidConfig
from anatomocap.core.joint_centres import PRESETS as JOINT_CENTRE_PRESETS
from anatomocap.core.joint_centres import JointCentreConfig
from anatomocap.core.kinematics import PRESETS as KINEMATICS_PRESETS
from anatomocap.core.synchronisation import SyncConfig
from anatomocap.core.triangulation import (
    DEFAULT_METHOD,
    METHODS,
    PRESETS,
    TEMPORAL_PRESETS,
    StrategicConfig,
    TemporalConfig,
)
from anatomocap.services.choices import (
    AUGMENT_MODES,
    AUGMENTERS,
    DEFAULT_AUGMENTER,
    DETECT_QUEUES,
    DETECTORS,
    EXPORT_FORMATS,
    MEDIAPIPE,
    SYNC_AUTO,
    SYNC_GIVEN,
    SYNC_NONE,
    parse_choice,
    parse_model_choice,
)
from anatomocap.services.stages.registry import DEFAULT_STAGES, expand_stages


@dataclass(frozen=True)
class ProcessOptions:
    """What a process request asks for (the scientific parameters of the job).

    Attributes:
        stages: stages to run (the stages they need are added).
        method: ``temporal`` (the default, ``DEFAULT_METHOD``: strategic, then the temporal model of
            docs/temporal-model.md), ``strategic`` (paper §III-D) or ``weighted`` (all cameras, eq. 2).
        preset: the triangulation preset (``paper``); ``triangulation`` overrides its fields.
        temporal: ``temporal`` only: overrides of the ``robust-smoother`` preset's fields.
        joint_centre_preset: ``c-motion`` (the paper's) or ``bell-1990-abstract``; ``joint_centres``
            overrides its coefficients.
        time_offset_s: added to each video frame's time to find the ground truth (trigger delay plus half
            the exposure, paper §III-B.1), seconds.
        export_formats: formats the export stage writes; ``y_up``: TRC in OpenSim's Y-up axes.
        detector: for detection from video: ``mediapipe`` (bundled) or ``model:<id>`` (a registered detector
            model of the trial's lab, pinned by its checksum when the job is created).
        detect_queue: the queue detection from video is sent to (the deployment's ``detect_queue`` setting).
        augment: one of :data:`AUGMENT_MODES` (``services/stages/augment.py``).
        augmenter: ``default`` (the lab's default augmenter model, else OpenCap's), ``opencap`` or
            ``model:<id>`` (a registered augmenter model of the lab, pinned by its checksum when the job is
            created).
        sync: the cameras' synchronisation (:func:`sync_config`): ``auto``, ``none``, {camera: offset s} (given
            by a lab manager), or None: the rig's default.
    """

    stages: tuple[str, ...] = DEFAULT_STAGES
    method: str = DEFAULT_METHOD
    preset: str = "paper"
    triangulation: Mapping[str, Any] = field(default_factory=dict)
    temporal: Mapping[str, Any] = field(default_factory=dict)
    joint_centre_preset: str = "c-motion"
    joint_centres: Mapping[str, Any] = field(default_factory=dict)
    time_offset_s: float = 0.0
    export_formats: tuple[str, ...] = EXPORT_FORMATS
    y_up: bool = False
    detector: str = MEDIAPIPE
    detect_queue: str = "gpu"
    augment: str = "auto"
    augmenter: str = DEFAULT_AUGMENTER
    sync: str | Mapping[str, float] | None = None


#: Given offsets beyond ± this are refused, seconds (the limit of the automatic search too).
MAX_SYNC_OFFSET_S = SyncConfig().max_offset_s


def sync_config(sync: str | Mapping[str, float] | None, cameras: Sequence[str],
                hardware_synchronised: bool) -> dict[str, Any]:
    """The job's ``sync`` configuration: {"choice": "none" | "auto"} or {"choice": "given", "offsets_s":
    {camera: s}}; None takes the rig's default (``none`` for a hardware-synchronised rig, else ``auto``).

    Given offsets name every camera of the rig, each within ± :data:`MAX_SYNC_OFFSET_S`, and one of them is 0
    (the reference, the first such camera in the rig's order).

    Raises:
        InvalidConfig: an unknown choice; given offsets naming a camera not in the rig, lacking one, not finite,
            beyond the limit, or none of them 0 (``camera`` names the camera).
    """
    if sync is None:
        return {"choice": SYNC_NONE if hardware_synchronised else SYNC_AUTO}
    if isinstance(sync, str):
        return {"choice": parse_choice(sync, (SYNC_AUTO, SYNC_NONE), "sync")}
    unknown = sorted(name[:70] for name in set(sync) - set(cameras))
    if unknown:
        raise InvalidConfig(f"sync offsets: camera {unknown[0]!r} is not a camera of the trial's rig "
                            f"({', '.join(cameras)})", field="sync", camera=unknown[0])
    missing = [c for c in cameras if c not in sync]
    if missing:
        raise InvalidConfig(f"sync offsets: camera {missing[0]!r} has no offset; give one for every camera of "
                            "the rig (0 for the reference camera)", field="sync", camera=missing[0])
    for camera in cameras:
        offset = sync[camera]
        if not math.isfinite(offset) or abs(offset) > MAX_SYNC_OFFSET_S:
            raise InvalidConfig(f"sync offsets: camera {camera!r}: {offset} s is beyond the limit of "
                                f"± {MAX_SYNC_OFFSET_S} s", field="sync", camera=camera,
                                offset_s=offset if math.isfinite(offset) else None, limit_s=MAX_SYNC_OFFSET_S)
    if not any(sync[c] == 0 for c in cameras):
        raise InvalidConfig("sync offsets: one camera, the reference, must have offset 0 (the others' are "
                            "measured from its first frame)", field="sync")
    return {"choice": SYNC_GIVEN, "offsets_s": {c: float(sync[c]) for c in cameras}}


def job_config(options: ProcessOptions) -> dict[str, Any]:
    """The complete, validated configuration snapshot of a job (every parameter spelled out).

    Raises:
        InvalidConfig: an unknown stage, method, preset, parameter or export format, or a value out of range.
    """
    if options.method not in METHODS:
        raise InvalidConfig(f"unknown method {options.method!r}; known: {list(METHODS)}", field="method")
    if options.preset not in PRESETS:
        raise InvalidConfig(f"unknown preset {options.preset!r}; known: {sorted(PRESETS)}", field="preset")
    triangulation = StrategicConfig.from_dict({**PRESETS[options.preset].to_dict(), **options.triangulation})
    if options.temporal and options.method != "temporal":
        raise InvalidConfig("temporal model parameters apply to the temporal method only", field="temporal")
    temporal = TemporalConfig.from_dict({**TEMPORAL_PRESETS["robust-smoother"].to_dict(), **options.temporal})
    if options.joint_centre_preset not in JOINT_CENTRE_PRESETS:
        raise InvalidConfig(f"unknown joint-centre preset {options.joint_centre_preset!r}; known: "
                            f"{sorted(JOINT_CENTRE_PRESETS)}", field="joint_centre_preset")
    base = JOINT_CENTRE_PRESETS[options.joint_centre_preset].to_dict()
    unknown = sorted(set(options.joint_centres) - set(base))
    if unknown:
        raise InvalidConfig(f"unknown joint-centre parameters {unknown}; known: {sorted(base)}",
                            field="joint_centres", unknown=unknown)
    centres = JointCentreConfig(**{**base, **options.joint_centres})
    formats = [f for f in EXPORT_FORMATS if f in options.export_formats]
    unknown = sorted(set(options.export_formats) - set(EXPORT_FORMATS))
    if unknown or not formats:
        raise InvalidConfig(f"export formats must be some of {list(EXPORT_FORMATS)}, got "
                            f"{list(options.export_formats)}", field="export_formats")
    if not math.isfinite(options.time_offset_s):
        raise InvalidConfig("time_offset_s must be finite", field="time_offset_s")
    if options.detect_queue not in DETECT_QUEUES:
        raise InvalidConfig(f"unknown detection queue {options.detect_queue!r}", field="detect_queue")
    detector = parse_model_choice(options.detector, DETECTORS, "detector", "detector model")
    augmenter = parse_model_choice(options.augmenter, AUGMENTERS, "augmenter", "augmenter model")
    return {
        "stages": list(expand_stages(options.stages)),
        "method": options.method,
        "preset": options.preset,
        "triangulation": triangulation.to_dict(),
        **({"temporal": temporal.to_dict()} if options.method == "temporal" else {}),
        "joint_centres": {"preset": options.joint_centre_preset, **centres.to_dict()},
        "report": {"time_offset_s": float(options.time_offset_s)},
        "export": {"formats": formats, "y_up": bool(options.y_up)},
        "detect": {"detector": detector, "queue": options.detect_queue, "frame_step": DEFAULT_FRAME_STEP},
        "augment": parse_choice(options.augment, AUGMENT_MODES, "augment"),
        "augmenter": augmenter,
        "kinematics": {"marker_set": "auto", **KINEMATICS_PRESETS["default"].to_dict()},
    }
