<?xml version="1.0" encoding="UTF-8" ?>
<OpenSimDocument Version="40000">
	<!-- Inverse kinematics of RRIS40 markers on the scaled Model_Pose2Sim_simple.osim. Marker weights:
	     10 pelvis and lower limb (the gait report's segments), 5 acromia, C7, elbows and wrists, 3 the
	     sternal notch, 1 head, xiphoid, T10 and hand; the lumbar flexion is held weakly at 0 as in the
	     wheel's IK_Setup_Pose2Sim_withoutHands_LSTM.xml. -->
	<InverseKinematicsTool>
		<results_directory>./</results_directory>
		<model_file>Unassigned</model_file>
		<constraint_weight>Inf</constraint_weight>
		<accuracy>1e-05</accuracy>
		<time_range> 0 1</time_range>
		<output_motion_file>Unassigned</output_motion_file>
		<report_errors>true</report_errors>
		<IKTaskSet>
			<objects>
				<IKMarkerTask name="RTEMP">
					<apply>true</apply>
					<weight>1</weight>
				</IKMarkerTask>
				<IKMarkerTask name="RHEAD">
					<apply>true</apply>
					<weight>1</weight>
				</IKMarkerTask>
				<IKMarkerTask name="LHEAD">
					<apply>true</apply>
					<weight>1</weight>
				</IKMarkerTask>
				<IKMarkerTask name="LTEMP">
					<apply>true</apply>
					<weight>1</weight>
				</IKMarkerTask>
				<IKMarkerTask name="RACR">
					<apply>true</apply>
					<weight>5</weight>
				</IKMarkerTask>
				<IKMarkerTask name="RHLE">
					<apply>true</apply>
					<weight>5</weight>
				</IKMarkerTask>
				<IKMarkerTask name="RHME">
					<apply>true</apply>
					<weight>5</weight>
				</IKMarkerTask>
				<IKMarkerTask name="RRSP">
					<apply>true</apply>
					<weight>5</weight>
				</IKMarkerTask>
				<IKMarkerTask name="RUSP">
					<apply>true</apply>
					<weight>5</weight>
				</IKMarkerTask>
				<IKMarkerTask name="RCAP">
					<apply>true</apply>
					<weight>1</weight>
				</IKMarkerTask>
				<IKMarkerTask name="RHMC2">
					<apply>true</apply>
					<weight>1</weight>
				</IKMarkerTask>
				<IKMarkerTask name="RFLE">
					<apply>true</apply>
					<weight>10</weight>
				</IKMarkerTask>
				<IKMarkerTask name="RFME">
					<apply>true</apply>
					<weight>10</weight>
				</IKMarkerTask>
				<IKMarkerTask name="RTAM">
					<apply>true</apply>
					<weight>10</weight>
				</IKMarkerTask>
				<IKMarkerTask name="RFAL">
					<apply>true</apply>
					<weight>10</weight>
				</IKMarkerTask>
				<IKMarkerTask name="RFCC">
					<apply>true</apply>
					<weight>10</weight>
				</IKMarkerTask>
				<IKMarkerTask name="RFMT1">
					<apply>true</apply>
					<weight>10</weight>
				</IKMarkerTask>
				<IKMarkerTask name="RFMT5">
					<apply>true</apply>
					<weight>10</weight>
				</IKMarkerTask>
				<IKMarkerTask name="STER">
					<apply>true</apply>
					<weight>3</weight>
				</IKMarkerTask>
				<IKMarkerTask name="XPRO">
					<apply>true</apply>
					<weight>1</weight>
				</IKMarkerTask>
				<IKMarkerTask name="C7">
					<apply>true</apply>
					<weight>5</weight>
				</IKMarkerTask>
				<IKMarkerTask name="T10">
					<apply>true</apply>
					<weight>1</weight>
				</IKMarkerTask>
				<IKMarkerTask name="RASIS">
					<apply>true</apply>
					<weight>10</weight>
				</IKMarkerTask>
				<IKMarkerTask name="LASIS">
					<apply>true</apply>
					<weight>10</weight>
				</IKMarkerTask>
				<IKMarkerTask name="LPSIS">
					<apply>true</apply>
					<weight>10</weight>
				</IKMarkerTask>
				<IKMarkerTask name="RPSIS">
					<apply>true</apply>
					<weight>10</weight>
				</IKMarkerTask>
				<IKMarkerTask name="LACR">
					<apply>true</apply>
					<weight>5</weight>
				</IKMarkerTask>
				<IKMarkerTask name="LHLE">
					<apply>true</apply>
					<weight>5</weight>
				</IKMarkerTask>
				<IKMarkerTask name="LHME">
					<apply>true</apply>
					<weight>5</weight>
				</IKMarkerTask>
				<IKMarkerTask name="LRSP">
					<apply>true</apply>
					<weight>5</weight>
				</IKMarkerTask>
				<IKMarkerTask name="LUSP">
					<apply>true</apply>
					<weight>5</weight>
				</IKMarkerTask>
				<IKMarkerTask name="LCAP">
					<apply>true</apply>
					<weight>1</weight>
				</IKMarkerTask>
				<IKMarkerTask name="LHMC2">
					<apply>true</apply>
					<weight>1</weight>
				</IKMarkerTask>
				<IKMarkerTask name="LFLE">
					<apply>true</apply>
					<weight>10</weight>
				</IKMarkerTask>
				<IKMarkerTask name="LFME">
					<apply>true</apply>
					<weight>10</weight>
				</IKMarkerTask>
				<IKMarkerTask name="LTAM">
					<apply>true</apply>
					<weight>10</weight>
				</IKMarkerTask>
				<IKMarkerTask name="LFAL">
					<apply>true</apply>
					<weight>10</weight>
				</IKMarkerTask>
				<IKMarkerTask name="LFCC">
					<apply>true</apply>
					<weight>10</weight>
				</IKMarkerTask>
				<IKMarkerTask name="LFMT1">
					<apply>true</apply>
					<weight>10</weight>
				</IKMarkerTask>
				<IKMarkerTask name="LFMT5">
					<apply>true</apply>
					<weight>10</weight>
				</IKMarkerTask>
				<IKCoordinateTask name="L5_S1_Flex_Ext">
					<apply>true</apply>
					<weight>0.1</weight>
					<value_type>default_value</value_type>
					<value>0</value>
				</IKCoordinateTask>
			</objects>
			<groups />
		</IKTaskSet>
		<marker_file>Unassigned</marker_file>
		<coordinate_file>Unassigned</coordinate_file>
		<report_marker_locations>false</report_marker_locations>
	</InverseKinematicsTool>
</OpenSimDocument>
