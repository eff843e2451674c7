"""OpenCap's augmented marker names and the reviewed map to RRIS40 labels.

OpenCap's LSTM augmenter v0.3 (Uhlrich et al., PLoS Comput. Biol. 2023; the ``_study`` marker set of its
LaiUhlrich2022 model, placements in the pose2sim wheel's ``OpenSim_Setup/Markers_LSTM.xml``) outputs 35
lower-body and 8 upper-body markers. Where an OpenCap marker sits on the same bony landmark as an RRIS40 one
(``shared/docs/MARKERSET.md``, "OpenCap lab set" column) it is renamed to the RRIS40 label; the others keep
their OpenCap names (thigh and shank clusters, OpenCap's own hip joint centres ``RHJC_study``/``LHJC_study``).

Reviewed, definition by definition:
- same landmark: ASIS, PSIS (iliac spines); ``knee``/``mknee`` = lateral/medial femoral epicondyles (FLE,
  FME); ``ankle``/``mankle`` = lateral/medial malleoli (FAL, TAM); ``calc`` = posterior calcaneus (FCC);
  ``5meta`` = 5th metatarsal head (FMT5); ``C7`` = C7 spinous process; ``lelbow``/``melbow`` = lateral/medial
  humeral epicondyles (HLE, HME); ``lwrist``/``mwrist`` = radial/ulnar styloids (RSP, USP: in the anatomical
  position the radius is lateral).
- approximate (``APPROXIMATE_RRIS40``): ``shoulder`` is OpenCap's acromion-region shoulder marker, not
  necessarily the superior aspect of the acromion (MARKERSET.md marks it ≈); ``toe`` sits on the calcaneus
  body 18.7 cm forward of its origin in Markers_LSTM.xml, near the 1st metatarsal head but placed on the
  forefoot's dorsum (MARKERSET.md maps ``r_toe`` to FMT1 without ≈; we mark it approximate to be safe).
"""

from __future__ import annotations

#: OpenCap v0.3 lower-body inputs (``Pose2Sim/markerAugmentation.py``, getOpenPoseMarkers_lowerExtremity2).
LOWER_FEATURES: tuple[str, ...] = (
    "Neck", "RShoulder", "LShoulder", "RHip", "LHip", "RKnee", "LKnee", "RAnkle", "LAnkle", "RHeel", "LHeel",
    "RSmallToe", "LSmallToe", "RBigToe", "LBigToe")

#: OpenCap v0.3 lower-body outputs, in the model's output order.
LOWER_RESPONSES: tuple[str, ...] = (
    "r.ASIS_study", "L.ASIS_study", "r.PSIS_study", "L.PSIS_study", "r_knee_study", "r_mknee_study",
    "r_ankle_study", "r_mankle_study", "r_toe_study", "r_5meta_study", "r_calc_study", "L_knee_study",
    "L_mknee_study", "L_ankle_study", "L_mankle_study", "L_toe_study", "L_calc_study", "L_5meta_study",
    "r_shoulder_study", "L_shoulder_study", "C7_study", "r_thigh1_study", "r_thigh2_study", "r_thigh3_study",
    "L_thigh1_study", "L_thigh2_study", "L_thigh3_study", "r_sh1_study", "r_sh2_study", "r_sh3_study",
    "L_sh1_study", "L_sh2_study", "L_sh3_study", "RHJC_study", "LHJC_study")

#: OpenCap v0.3 upper-body inputs (getMarkers_upperExtremity_noPelvis2).
UPPER_FEATURES: tuple[str, ...] = ("Neck", "RShoulder", "LShoulder", "RElbow", "LElbow", "RWrist", "LWrist")

#: OpenCap v0.3 upper-body outputs.
UPPER_RESPONSES: tuple[str, ...] = (
    "r_lelbow_study", "r_melbow_study", "r_lwrist_study", "r_mwrist_study", "L_lelbow_study", "L_melbow_study",
    "L_lwrist_study", "L_mwrist_study")


def _sides(template: dict[str, str]) -> dict[str, str]:
    out = {}
    for src, dst in template.items():
        out[src.format(s="r")] = dst.format(S="R")
        out[src.format(s="L")] = dst.format(S="L")
    return out


#: OpenCap marker → RRIS40 label, for the landmarks that are the same or approximately the same.
OPENCAP_TO_RRIS40: dict[str, str] = {
    **_sides({"{s}.ASIS_study": "{S}ASIS", "{s}.PSIS_study": "{S}PSIS", "{s}_knee_study": "{S}FLE",
              "{s}_mknee_study": "{S}FME", "{s}_ankle_study": "{S}FAL", "{s}_mankle_study": "{S}TAM",
              "{s}_calc_study": "{S}FCC", "{s}_toe_study": "{S}FMT1", "{s}_5meta_study": "{S}FMT5",
              "{s}_shoulder_study": "{S}ACR", "{s}_lelbow_study": "{S}HLE", "{s}_melbow_study": "{S}HME",
              "{s}_lwrist_study": "{S}RSP", "{s}_mwrist_study": "{S}USP"}),
    "C7_study": "C7",
}

#: RRIS40 labels whose OpenCap source is only approximately the same landmark.
APPROXIMATE_RRIS40: frozenset[str] = frozenset({"RACR", "LACR", "RFMT1", "LFMT1"})

#: OpenCap's own hip joint centres, reported beside ours.
OPENCAP_HIP_CENTRES: dict[str, str] = {"RHJC_study": "RHJC", "LHJC_study": "LHJC"}


def output_name(opencap_name: str) -> str:
    """The name an augmented marker gets in our outputs: its RRIS40 label where mapped, else OpenCap's."""
    return OPENCAP_TO_RRIS40.get(opencap_name, opencap_name)
