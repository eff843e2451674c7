<?xml version="1.0" encoding="UTF-8" ?>
<OpenSimDocument Version="40000">
	<!-- Scaling of Model_Pose2Sim_simple.osim from an RRIS40 static trial: segment lengths from marker-pair
	     distances (the pairs of the wheel's Scaling_Setup_Pose2Sim_LSTM.xml, with the femur from ASIS to the
	     femoral epicondyles since RRIS40 has no hip-joint-centre marker, and the pelvis from the ASIS width
	     alone, as gait2392's setup does: skin-marker ASIS-PSIS depth overstates the bony pelvis), then the
	     MarkerPlacer. Its coordinate tasks below (knees, ankles, subtalar and toe joints held at 0) are this
	     file's own and apply only with KinematicsConfig(static_neutral=None), the "setup-files" preset; by
	     default anatomocap.pipeline.kinematics replaces them by the static neutral that every marker set shares
	     (hip flexion, knee and ankle at 0). Paths, mass, height and time range are set there too. -->
	<ScaleTool name="RRIS40_scaled">
		<mass>-1</mass>
		<height>-1</height>
		<age>-1</age>
		<notes>anatomocap</notes>
		<GenericModelMaker>
			<model_file>Unassigned</model_file>
			<marker_set_file>Unassigned</marker_set_file>
		</GenericModelMaker>
		<ModelScaler>
			<apply>true</apply>
			<scaling_order> measurements</scaling_order>
			<MeasurementSet>
				<objects>
					<Measurement name="foot">
						<apply>true</apply>
						<MarkerPairSet>
							<objects>
								<MarkerPair><markers> RFCC RFMT1</markers></MarkerPair>
								<MarkerPair><markers> RFCC RFMT5</markers></MarkerPair>
								<MarkerPair><markers> LFCC LFMT1</markers></MarkerPair>
								<MarkerPair><markers> LFCC LFMT5</markers></MarkerPair>
							</objects>
							<groups />
						</MarkerPairSet>
						<BodyScaleSet>
							<objects>
								<BodyScale name="talus_r"><axes> X Y Z</axes></BodyScale>
								<BodyScale name="calcn_r"><axes> X Y Z</axes></BodyScale>
								<BodyScale name="toes_r"><axes> X Y Z</axes></BodyScale>
								<BodyScale name="talus_l"><axes> X Y Z</axes></BodyScale>
								<BodyScale name="calcn_l"><axes> X Y Z</axes></BodyScale>
								<BodyScale name="toes_l"><axes> X Y Z</axes></BodyScale>
							</objects>
							<groups />
						</BodyScaleSet>
					</Measurement>
					<Measurement name="tibia_r">
						<apply>true</apply>
						<MarkerPairSet>
							<objects>
								<MarkerPair><markers> RFLE RFAL</markers></MarkerPair>
								<MarkerPair><markers> RFME RTAM</markers></MarkerPair>
							</objects>
							<groups />
						</MarkerPairSet>
						<BodyScaleSet>
							<objects>
								<BodyScale name="tibia_r"><axes> X Y Z</axes></BodyScale>
							</objects>
							<groups />
						</BodyScaleSet>
					</Measurement>
					<Measurement name="tibia_l">
						<apply>true</apply>
						<MarkerPairSet>
							<objects>
								<MarkerPair><markers> LFLE LFAL</markers></MarkerPair>
								<MarkerPair><markers> LFME LTAM</markers></MarkerPair>
							</objects>
							<groups />
						</MarkerPairSet>
						<BodyScaleSet>
							<objects>
								<BodyScale name="tibia_l"><axes> X Y Z</axes></BodyScale>
							</objects>
							<groups />
						</BodyScaleSet>
					</Measurement>
					<Measurement name="femur_r">
						<apply>true</apply>
						<MarkerPairSet>
							<objects>
								<MarkerPair><markers> RASIS RFLE</markers></MarkerPair>
								<MarkerPair><markers> RASIS RFME</markers></MarkerPair>
							</objects>
							<groups />
						</MarkerPairSet>
						<BodyScaleSet>
							<objects>
								<BodyScale name="femur_r"><axes> X Y Z</axes></BodyScale>
							</objects>
							<groups />
						</BodyScaleSet>
					</Measurement>
					<Measurement name="femur_l">
						<apply>true</apply>
						<MarkerPairSet>
							<objects>
								<MarkerPair><markers> LASIS LFLE</markers></MarkerPair>
								<MarkerPair><markers> LASIS LFME</markers></MarkerPair>
							</objects>
							<groups />
						</MarkerPairSet>
						<BodyScaleSet>
							<objects>
								<BodyScale name="femur_l"><axes> X Y Z</axes></BodyScale>
							</objects>
							<groups />
						</BodyScaleSet>
					</Measurement>
					<Measurement name="pelvis">
						<apply>true</apply>
						<MarkerPairSet>
							<objects>
								<MarkerPair><markers> RASIS LASIS</markers></MarkerPair>
							</objects>
							<groups />
						</MarkerPairSet>
						<BodyScaleSet>
							<objects>
								<BodyScale name="pelvis"><axes> X Y Z</axes></BodyScale>
								<BodyScale name="sacrum"><axes> X Y Z</axes></BodyScale>
							</objects>
							<groups />
						</BodyScaleSet>
					</Measurement>
					<Measurement name="torsoXY">
						<apply>true</apply>
						<MarkerPairSet>
							<objects>
								<MarkerPair><markers> RACR RPSIS</markers></MarkerPair>
								<MarkerPair><markers> LACR LPSIS</markers></MarkerPair>
								<MarkerPair><markers> C7 RPSIS</markers></MarkerPair>
								<MarkerPair><markers> C7 LPSIS</markers></MarkerPair>
							</objects>
							<groups />
						</MarkerPairSet>
						<BodyScaleSet>
							<objects>
								<BodyScale name="torso"><axes> X Y</axes></BodyScale>
								<BodyScale name="head"><axes> X Y</axes></BodyScale>
							</objects>
							<groups />
						</BodyScaleSet>
					</Measurement>
					<Measurement name="torsoZ">
						<apply>true</apply>
						<MarkerPairSet>
							<objects>
								<MarkerPair><markers> RACR LACR</markers></MarkerPair>
							</objects>
							<groups />
						</MarkerPairSet>
						<BodyScaleSet>
							<objects>
								<BodyScale name="torso"><axes> Z</axes></BodyScale>
								<BodyScale name="head"><axes> Z</axes></BodyScale>
							</objects>
							<groups />
						</BodyScaleSet>
					</Measurement>
					<Measurement name="humerus">
						<apply>true</apply>
						<MarkerPairSet>
							<objects>
								<MarkerPair><markers> RACR RHLE</markers></MarkerPair>
								<MarkerPair><markers> RACR RHME</markers></MarkerPair>
								<MarkerPair><markers> LACR LHLE</markers></MarkerPair>
								<MarkerPair><markers> LACR LHME</markers></MarkerPair>
							</objects>
							<groups />
						</MarkerPairSet>
						<BodyScaleSet>
							<objects>
								<BodyScale name="humerus_r"><axes> X Y Z</axes></BodyScale>
								<BodyScale name="humerus_l"><axes> X Y Z</axes></BodyScale>
							</objects>
							<groups />
						</BodyScaleSet>
					</Measurement>
					<Measurement name="radius">
						<apply>true</apply>
						<MarkerPairSet>
							<objects>
								<MarkerPair><markers> RHLE RRSP</markers></MarkerPair>
								<MarkerPair><markers> RHME RUSP</markers></MarkerPair>
								<MarkerPair><markers> LHLE LRSP</markers></MarkerPair>
								<MarkerPair><markers> LHME LUSP</markers></MarkerPair>
							</objects>
							<groups />
						</MarkerPairSet>
						<BodyScaleSet>
							<objects>
								<BodyScale name="ulna_r"><axes> X Y Z</axes></BodyScale>
								<BodyScale name="radius_r"><axes> X Y Z</axes></BodyScale>
								<BodyScale name="hand_r"><axes> X Y Z</axes></BodyScale>
								<BodyScale name="ulna_l"><axes> X Y Z</axes></BodyScale>
								<BodyScale name="radius_l"><axes> X Y Z</axes></BodyScale>
								<BodyScale name="hand_l"><axes> X Y Z</axes></BodyScale>
							</objects>
							<groups />
						</BodyScaleSet>
					</Measurement>
				</objects>
				<groups />
			</MeasurementSet>
			<ScaleSet><objects /><groups /></ScaleSet>
			<marker_file>Unassigned</marker_file>
			<time_range> 0 1</time_range>
			<preserve_mass_distribution>true</preserve_mass_distribution>
			<output_model_file>Unassigned</output_model_file>
			<output_scale_file>Unassigned</output_scale_file>
		</ModelScaler>
		<MarkerPlacer>
			<apply>true</apply>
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
					<IKCoordinateTask name="knee_angle_r">
						<apply>true</apply>
						<weight>10</weight>
						<value_type>manual_value</value_type>
						<value>0</value>
					</IKCoordinateTask>
					<IKCoordinateTask name="knee_angle_l">
						<apply>true</apply>
						<weight>10</weight>
						<value_type>manual_value</value_type>
						<value>0</value>
					</IKCoordinateTask>
					<IKCoordinateTask name="ankle_angle_r">
						<apply>true</apply>
						<weight>10</weight>
						<value_type>manual_value</value_type>
						<value>0</value>
					</IKCoordinateTask>
					<IKCoordinateTask name="ankle_angle_l">
						<apply>true</apply>
						<weight>10</weight>
						<value_type>manual_value</value_type>
						<value>0</value>
					</IKCoordinateTask>
					<IKCoordinateTask name="subtalar_angle_r">
						<apply>true</apply>
						<weight>10</weight>
						<value_type>manual_value</value_type>
						<value>0</value>
					</IKCoordinateTask>
					<IKCoordinateTask name="subtalar_angle_l">
						<apply>true</apply>
						<weight>10</weight>
						<value_type>manual_value</value_type>
						<value>0</value>
					</IKCoordinateTask>
					<IKCoordinateTask name="mtp_angle_r">
						<apply>true</apply>
						<weight>10</weight>
						<value_type>manual_value</value_type>
						<value>0</value>
					</IKCoordinateTask>
					<IKCoordinateTask name="mtp_angle_l">
						<apply>true</apply>
						<weight>10</weight>
						<value_type>manual_value</value_type>
						<value>0</value>
					</IKCoordinateTask>
				</objects>
				<groups />
			</IKTaskSet>
			<marker_file>Unassigned</marker_file>
			<coordinate_file>Unassigned</coordinate_file>
			<time_range> 0 1</time_range>
			<output_motion_file>Unassigned</output_motion_file>
			<output_model_file>Unassigned</output_model_file>
			<output_marker_file>Unassigned</output_marker_file>
			<max_marker_movement>-1</max_marker_movement>
		</MarkerPlacer>
	</ScaleTool>
</OpenSimDocument>
