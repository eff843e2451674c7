<?xml version="1.0" encoding="UTF-8" ?>
<OpenSimDocument Version="40000">
	<!-- RRIS40 anatomical landmarks (Jatesiktat et al.; docs MARKERSET.md) on Model_Pose2Sim_simple.osim
	     (pose2sim 0.10.49). Bodies and places follow MARKERSET.md's segment and landmark; where OpenCap's
	     Markers_LSTM.xml has the same landmark its location is used; the others are placed from the model's
	     joint frames (head_torso, acromial, radius_hand) and are refined by the static trial's MarkerPlacer.
	     IK weights: anatomocap/kinematics/data/IK_Setup_RRIS40.xml. -->
	<MarkerSet name="RRIS40">
		<objects>
			<Marker name="RTEMP">
				<!-- over the right temple -->
				<socket_parent_frame>/bodyset/head</socket_parent_frame>
				<location>0.0600 0.0600 0.0680</location>
				<fixed>false</fixed>
			</Marker>
			<Marker name="RHEAD">
				<!-- middle of the right eyebrow, above the eye (Markers_LSTM REye at 0.0845 0.0453 0.0311) -->
				<socket_parent_frame>/bodyset/head</socket_parent_frame>
				<location>0.0920 0.0660 0.0300</location>
				<fixed>false</fixed>
			</Marker>
			<Marker name="LHEAD">
				<!-- middle of the left eyebrow -->
				<socket_parent_frame>/bodyset/head</socket_parent_frame>
				<location>0.0920 0.0660 -0.0300</location>
				<fixed>false</fixed>
			</Marker>
			<Marker name="LTEMP">
				<!-- over the left temple -->
				<socket_parent_frame>/bodyset/head</socket_parent_frame>
				<location>0.0600 0.0600 -0.0680</location>
				<fixed>false</fixed>
			</Marker>
			<Marker name="RACR">
				<!-- superior acromion (Markers_LSTM r_shoulder_study) -->
				<socket_parent_frame>/bodyset/torso</socket_parent_frame>
				<location>0.0000 0.4180 0.1420</location>
				<fixed>false</fixed>
			</Marker>
			<Marker name="RHLE">
				<!-- lateral humeral epicondyle (Markers_LSTM r_lelbow_study) -->
				<socket_parent_frame>/bodyset/humerus_r</socket_parent_frame>
				<location>0.0150 -0.2800 0.0400</location>
				<fixed>false</fixed>
			</Marker>
			<Marker name="RHME">
				<!-- medial humeral epicondyle (Markers_LSTM r_melbow_study) -->
				<socket_parent_frame>/bodyset/humerus_r</socket_parent_frame>
				<location>0.0022 -0.2860 -0.0500</location>
				<fixed>false</fixed>
			</Marker>
			<Marker name="RRSP">
				<!-- radial styloid (Markers_LSTM r_lwrist_study) -->
				<socket_parent_frame>/bodyset/radius_r</socket_parent_frame>
				<location>0.0005 -0.2250 0.0500</location>
				<fixed>false</fixed>
			</Marker>
			<Marker name="RUSP">
				<!-- ulnar styloid (Markers_LSTM r_mwrist_study) -->
				<socket_parent_frame>/bodyset/radius_r</socket_parent_frame>
				<location>-0.0220 -0.2250 -0.0220</location>
				<fixed>false</fixed>
			</Marker>
			<Marker name="RCAP">
				<!-- dorsal capitate, 35 mm distal to the wrist joint -->
				<socket_parent_frame>/bodyset/hand_r</socket_parent_frame>
				<location>-0.0150 -0.0350 0.0050</location>
				<fixed>false</fixed>
			</Marker>
			<Marker name="RHMC2">
				<!-- dorsal 2nd metacarpophalangeal joint -->
				<socket_parent_frame>/bodyset/hand_r</socket_parent_frame>
				<location>-0.0100 -0.0850 0.0250</location>
				<fixed>false</fixed>
			</Marker>
			<Marker name="RFLE">
				<!-- lateral femoral epicondyle (Markers_LSTM r_knee_study) -->
				<socket_parent_frame>/bodyset/femur_r</socket_parent_frame>
				<location>0.0080 -0.4040 0.0550</location>
				<fixed>false</fixed>
			</Marker>
			<Marker name="RFME">
				<!-- medial femoral epicondyle (Markers_LSTM r_mknee_study) -->
				<socket_parent_frame>/bodyset/femur_r</socket_parent_frame>
				<location>0.0110 -0.4010 -0.0550</location>
				<fixed>false</fixed>
			</Marker>
			<Marker name="RTAM">
				<!-- medial malleolus (Markers_LSTM r_mankle_study) -->
				<socket_parent_frame>/bodyset/tibia_r</socket_parent_frame>
				<location>0.0060 -0.3800 -0.0380</location>
				<fixed>false</fixed>
			</Marker>
			<Marker name="RFAL">
				<!-- lateral malleolus (Markers_LSTM r_ankle_study) -->
				<socket_parent_frame>/bodyset/tibia_r</socket_parent_frame>
				<location>-0.0200 -0.3850 0.0530</location>
				<fixed>false</fixed>
			</Marker>
			<Marker name="RFCC">
				<!-- posterior calcaneus (Markers_LSTM r_calc_study) -->
				<socket_parent_frame>/bodyset/calcn_r</socket_parent_frame>
				<location>-0.0322 0.0326 -0.0112</location>
				<fixed>false</fixed>
			</Marker>
			<Marker name="RFMT1">
				<!-- 1st metatarsal head, medial-dorsal (Markers_LSTM r_toe_study at 0.1868 0.0084 0.0053 is the 2nd) -->
				<socket_parent_frame>/bodyset/calcn_r</socket_parent_frame>
				<location>0.1700 0.0100 -0.0250</location>
				<fixed>false</fixed>
			</Marker>
			<Marker name="RFMT5">
				<!-- 5th metatarsal head (Markers_LSTM r_5meta_study) -->
				<socket_parent_frame>/bodyset/calcn_r</socket_parent_frame>
				<location>0.1400 0.0050 0.0650</location>
				<fixed>false</fixed>
			</Marker>
			<Marker name="STER">
				<!-- suprasternal notch, 125 mm anterior of and 35 mm below C7 -->
				<socket_parent_frame>/bodyset/torso</socket_parent_frame>
				<location>0.0450 0.3850 0.0000</location>
				<fixed>false</fixed>
			</Marker>
			<Marker name="XPRO">
				<!-- xiphoid process, 165 mm below the notch -->
				<socket_parent_frame>/bodyset/torso</socket_parent_frame>
				<location>0.0900 0.2200 0.0000</location>
				<fixed>false</fixed>
			</Marker>
			<Marker name="C7">
				<!-- spinous process of C7 (Markers_LSTM C7_study) -->
				<socket_parent_frame>/bodyset/torso</socket_parent_frame>
				<location>-0.0800 0.4200 0.0030</location>
				<fixed>false</fixed>
			</Marker>
			<Marker name="T10">
				<!-- spinous process of T10, 220 mm below C7 -->
				<socket_parent_frame>/bodyset/torso</socket_parent_frame>
				<location>-0.1000 0.2000 0.0000</location>
				<fixed>false</fixed>
			</Marker>
			<Marker name="RASIS">
				<!-- right ASIS (Markers_LSTM r.ASIS_study) -->
				<socket_parent_frame>/bodyset/pelvis</socket_parent_frame>
				<location>0.0280 0.0100 0.1280</location>
				<fixed>false</fixed>
			</Marker>
			<Marker name="LASIS">
				<!-- left ASIS -->
				<socket_parent_frame>/bodyset/pelvis</socket_parent_frame>
				<location>0.0280 0.0100 -0.1280</location>
				<fixed>false</fixed>
			</Marker>
			<Marker name="LPSIS">
				<!-- left PSIS (Markers_LSTM L.PSIS_study) -->
				<socket_parent_frame>/bodyset/pelvis</socket_parent_frame>
				<location>-0.1540 0.0250 -0.0500</location>
				<fixed>false</fixed>
			</Marker>
			<Marker name="RPSIS">
				<!-- right PSIS -->
				<socket_parent_frame>/bodyset/pelvis</socket_parent_frame>
				<location>-0.1540 0.0250 0.0500</location>
				<fixed>false</fixed>
			</Marker>
			<Marker name="LACR">
				<!-- superior acromion (Markers_LSTM L_shoulder_study) -->
				<socket_parent_frame>/bodyset/torso</socket_parent_frame>
				<location>0.0000 0.4180 -0.1420</location>
				<fixed>false</fixed>
			</Marker>
			<Marker name="LHLE">
				<!-- lateral humeral epicondyle (Markers_LSTM r_lelbow_study) -->
				<socket_parent_frame>/bodyset/humerus_l</socket_parent_frame>
				<location>0.0150 -0.2800 -0.0400</location>
				<fixed>false</fixed>
			</Marker>
			<Marker name="LHME">
				<!-- medial humeral epicondyle (Markers_LSTM r_melbow_study) -->
				<socket_parent_frame>/bodyset/humerus_l</socket_parent_frame>
				<location>0.0022 -0.2860 0.0500</location>
				<fixed>false</fixed>
			</Marker>
			<Marker name="LRSP">
				<!-- radial styloid (Markers_LSTM r_lwrist_study) -->
				<socket_parent_frame>/bodyset/radius_l</socket_parent_frame>
				<location>0.0005 -0.2250 -0.0500</location>
				<fixed>false</fixed>
			</Marker>
			<Marker name="LUSP">
				<!-- ulnar styloid (Markers_LSTM r_mwrist_study) -->
				<socket_parent_frame>/bodyset/radius_l</socket_parent_frame>
				<location>-0.0220 -0.2250 0.0220</location>
				<fixed>false</fixed>
			</Marker>
			<Marker name="LCAP">
				<!-- dorsal capitate, 35 mm distal to the wrist joint -->
				<socket_parent_frame>/bodyset/hand_l</socket_parent_frame>
				<location>-0.0150 -0.0350 -0.0050</location>
				<fixed>false</fixed>
			</Marker>
			<Marker name="LHMC2">
				<!-- dorsal 2nd metacarpophalangeal joint -->
				<socket_parent_frame>/bodyset/hand_l</socket_parent_frame>
				<location>-0.0100 -0.0850 -0.0250</location>
				<fixed>false</fixed>
			</Marker>
			<Marker name="LFLE">
				<!-- lateral femoral epicondyle (Markers_LSTM r_knee_study) -->
				<socket_parent_frame>/bodyset/femur_l</socket_parent_frame>
				<location>0.0080 -0.4040 -0.0550</location>
				<fixed>false</fixed>
			</Marker>
			<Marker name="LFME">
				<!-- medial femoral epicondyle (Markers_LSTM r_mknee_study) -->
				<socket_parent_frame>/bodyset/femur_l</socket_parent_frame>
				<location>0.0110 -0.4010 0.0550</location>
				<fixed>false</fixed>
			</Marker>
			<Marker name="LTAM">
				<!-- medial malleolus (Markers_LSTM r_mankle_study) -->
				<socket_parent_frame>/bodyset/tibia_l</socket_parent_frame>
				<location>0.0060 -0.3800 0.0380</location>
				<fixed>false</fixed>
			</Marker>
			<Marker name="LFAL">
				<!-- lateral malleolus (Markers_LSTM r_ankle_study) -->
				<socket_parent_frame>/bodyset/tibia_l</socket_parent_frame>
				<location>-0.0200 -0.3850 -0.0530</location>
				<fixed>false</fixed>
			</Marker>
			<Marker name="LFCC">
				<!-- posterior calcaneus (Markers_LSTM r_calc_study) -->
				<socket_parent_frame>/bodyset/calcn_l</socket_parent_frame>
				<location>-0.0322 0.0326 0.0112</location>
				<fixed>false</fixed>
			</Marker>
			<Marker name="LFMT1">
				<!-- 1st metatarsal head, medial-dorsal (Markers_LSTM r_toe_study at 0.1868 0.0084 0.0053 is the 2nd) -->
				<socket_parent_frame>/bodyset/calcn_l</socket_parent_frame>
				<location>0.1700 0.0100 0.0250</location>
				<fixed>false</fixed>
			</Marker>
			<Marker name="LFMT5">
				<!-- 5th metatarsal head (Markers_LSTM r_5meta_study) -->
				<socket_parent_frame>/bodyset/calcn_l</socket_parent_frame>
				<location>0.1400 0.0050 -0.0650</location>
				<fixed>false</fixed>
			</Marker>
		</objects>
		<groups />
	</MarkerSet>
</OpenSimDocument>
