<?xml version="1.0" encoding="UTF-8"?>
<!-- Template of the modelDescription.xml of the native (C) dynamics FMU: build_native.py fills in
     @GUID@ (a hash of the C source and this file) and zips it with the compiled binary. The variables
     are those of SatelliteDynamics (fmus/swarm_fmu_dynamics.py): names, value references, causalities,
     variabilities, start values and units (a test compares them). -->
<fmiModelDescription fmiVersion="2.0" modelName="NativeSatelliteDynamics" guid="@GUID@" generationTool="swarm-fmu tests (hand-written C)" variableNamingConvention="structured" description="Rigid-body attitude dynamics with MRP kinematics, in C (swarm-fmu test FMU)" author="swarm-fmu" license="MIT">
	<CoSimulation modelIdentifier="NativeSatelliteDynamics" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="false" canSerializeFMUstate="false" providesDirectionalDerivative="false"/>
	<UnitDefinitions>
		<Unit name="1">
			<BaseUnit/>
		</Unit>
		<Unit name="N.m">
			<BaseUnit kg="1" m="2" s="-2"/>
		</Unit>
		<Unit name="kg.m2">
			<BaseUnit kg="1" m="2"/>
		</Unit>
		<Unit name="rad/s">
			<BaseUnit s="-1" rad="1"/>
			<DisplayUnit name="deg/s" factor="57.29577951308232"/>
		</Unit>
		<Unit name="s">
			<BaseUnit s="1"/>
		</Unit>
	</UnitDefinitions>
	<LogCategories>
		<Category name="logStatusWarning" description="Log messages with fmi2Warning status."/>
		<Category name="logStatusDiscard" description="Log messages with fmi2Discard status."/>
		<Category name="logStatusError" description="Log messages with fmi2Error status."/>
		<Category name="logStatusFatal" description="Log messages with fmi2Fatal status."/>
		<Category name="logAll" description="Log all messages."/>
	</LogCategories>
	<ModelVariables>
		<ScalarVariable name="J[1]" valueReference="0" description="true inertia J (row-major J[1]..J[9] = J11 J12 J13 J21 ..) (component 1)" causality="parameter" variability="fixed">
			<Real start="1" unit="kg.m2"/>
		</ScalarVariable>
		<ScalarVariable name="J[2]" valueReference="1" description="true inertia J (row-major J[1]..J[9] = J11 J12 J13 J21 ..) (component 2)" causality="parameter" variability="fixed">
			<Real start="0" unit="kg.m2"/>
		</ScalarVariable>
		<ScalarVariable name="J[3]" valueReference="2" description="true inertia J (row-major J[1]..J[9] = J11 J12 J13 J21 ..) (component 3)" causality="parameter" variability="fixed">
			<Real start="0" unit="kg.m2"/>
		</ScalarVariable>
		<ScalarVariable name="J[4]" valueReference="3" description="true inertia J (row-major J[1]..J[9] = J11 J12 J13 J21 ..) (component 4)" causality="parameter" variability="fixed">
			<Real start="0" unit="kg.m2"/>
		</ScalarVariable>
		<ScalarVariable name="J[5]" valueReference="4" description="true inertia J (row-major J[1]..J[9] = J11 J12 J13 J21 ..) (component 5)" causality="parameter" variability="fixed">
			<Real start="1" unit="kg.m2"/>
		</ScalarVariable>
		<ScalarVariable name="J[6]" valueReference="5" description="true inertia J (row-major J[1]..J[9] = J11 J12 J13 J21 ..) (component 6)" causality="parameter" variability="fixed">
			<Real start="0" unit="kg.m2"/>
		</ScalarVariable>
		<ScalarVariable name="J[7]" valueReference="6" description="true inertia J (row-major J[1]..J[9] = J11 J12 J13 J21 ..) (component 7)" causality="parameter" variability="fixed">
			<Real start="0" unit="kg.m2"/>
		</ScalarVariable>
		<ScalarVariable name="J[8]" valueReference="7" description="true inertia J (row-major J[1]..J[9] = J11 J12 J13 J21 ..) (component 8)" causality="parameter" variability="fixed">
			<Real start="0" unit="kg.m2"/>
		</ScalarVariable>
		<ScalarVariable name="J[9]" valueReference="8" description="true inertia J (row-major J[1]..J[9] = J11 J12 J13 J21 ..) (component 9)" causality="parameter" variability="fixed">
			<Real start="1" unit="kg.m2"/>
		</ScalarVariable>
		<ScalarVariable name="sigma0[1]" valueReference="9" description="initial MRP sigma_BN (component 1)" causality="parameter" variability="fixed">
			<Real start="0" unit="1"/>
		</ScalarVariable>
		<ScalarVariable name="sigma0[2]" valueReference="10" description="initial MRP sigma_BN (component 2)" causality="parameter" variability="fixed">
			<Real start="0" unit="1"/>
		</ScalarVariable>
		<ScalarVariable name="sigma0[3]" valueReference="11" description="initial MRP sigma_BN (component 3)" causality="parameter" variability="fixed">
			<Real start="0" unit="1"/>
		</ScalarVariable>
		<ScalarVariable name="omega0[1]" valueReference="12" description="initial body rate omega_BN_B (component 1)" causality="parameter" variability="fixed">
			<Real start="0" unit="rad/s" displayUnit="deg/s"/>
		</ScalarVariable>
		<ScalarVariable name="omega0[2]" valueReference="13" description="initial body rate omega_BN_B (component 2)" causality="parameter" variability="fixed">
			<Real start="0" unit="rad/s" displayUnit="deg/s"/>
		</ScalarVariable>
		<ScalarVariable name="omega0[3]" valueReference="14" description="initial body rate omega_BN_B (component 3)" causality="parameter" variability="fixed">
			<Real start="0" unit="rad/s" displayUnit="deg/s"/>
		</ScalarVariable>
		<ScalarVariable name="disturbance_B[1]" valueReference="15" description="constant disturbance torque, body frame (component 1)" causality="parameter" variability="fixed">
			<Real start="0" unit="N.m"/>
		</ScalarVariable>
		<ScalarVariable name="disturbance_B[2]" valueReference="16" description="constant disturbance torque, body frame (component 2)" causality="parameter" variability="fixed">
			<Real start="0" unit="N.m"/>
		</ScalarVariable>
		<ScalarVariable name="disturbance_B[3]" valueReference="17" description="constant disturbance torque, body frame (component 3)" causality="parameter" variability="fixed">
			<Real start="0" unit="N.m"/>
		</ScalarVariable>
		<ScalarVariable name="substeps" valueReference="18" description="RK4 substeps per communication step, 1 to 10000" causality="parameter" variability="fixed">
			<Integer start="1" min="1" max="10000"/>
		</ScalarVariable>
		<ScalarVariable name="torque_B[1]" valueReference="19" description="control torque to apply (see torque_applied_B), body frame (component 1)" causality="input" variability="continuous">
			<Real start="0" unit="N.m"/>
		</ScalarVariable>
		<ScalarVariable name="torque_B[2]" valueReference="20" description="control torque to apply (see torque_applied_B), body frame (component 2)" causality="input" variability="continuous">
			<Real start="0" unit="N.m"/>
		</ScalarVariable>
		<ScalarVariable name="torque_B[3]" valueReference="21" description="control torque to apply (see torque_applied_B), body frame (component 3)" causality="input" variability="continuous">
			<Real start="0" unit="N.m"/>
		</ScalarVariable>
		<ScalarVariable name="sigma_BN[1]" valueReference="22" description="MRP of body B w.r.t. inertial N (short set) (component 1)" causality="output" variability="continuous" initial="exact">
			<Real start="0" unit="1"/>
		</ScalarVariable>
		<ScalarVariable name="sigma_BN[2]" valueReference="23" description="MRP of body B w.r.t. inertial N (short set) (component 2)" causality="output" variability="continuous" initial="exact">
			<Real start="0" unit="1"/>
		</ScalarVariable>
		<ScalarVariable name="sigma_BN[3]" valueReference="24" description="MRP of body B w.r.t. inertial N (short set) (component 3)" causality="output" variability="continuous" initial="exact">
			<Real start="0" unit="1"/>
		</ScalarVariable>
		<ScalarVariable name="omega_BN_B[1]" valueReference="25" description="body rate w.r.t. N in body frame (component 1)" causality="output" variability="continuous" initial="exact">
			<Real start="0" unit="rad/s" displayUnit="deg/s"/>
		</ScalarVariable>
		<ScalarVariable name="omega_BN_B[2]" valueReference="26" description="body rate w.r.t. N in body frame (component 2)" causality="output" variability="continuous" initial="exact">
			<Real start="0" unit="rad/s" displayUnit="deg/s"/>
		</ScalarVariable>
		<ScalarVariable name="omega_BN_B[3]" valueReference="27" description="body rate w.r.t. N in body frame (component 3)" causality="output" variability="continuous" initial="exact">
			<Real start="0" unit="rad/s" displayUnit="deg/s"/>
		</ScalarVariable>
		<ScalarVariable name="shadow_switches" valueReference="28" description="number of switches to the MRP shadow set so far" causality="output" variability="discrete" initial="exact">
			<Integer start="0"/>
		</ScalarVariable>
		<ScalarVariable name="actuator_fail_time" valueReference="29" description="from the first step starting at or after this time the actuators are stuck (+inf: never)" causality="parameter" variability="fixed">
			<Real start="1e+300" unit="s"/>
		</ScalarVariable>
		<ScalarVariable name="actuator_stuck_B[1]" valueReference="30" description="torque of the failed actuators, body frame (component 1)" causality="parameter" variability="fixed">
			<Real start="0" unit="N.m"/>
		</ScalarVariable>
		<ScalarVariable name="actuator_stuck_B[2]" valueReference="31" description="torque of the failed actuators, body frame (component 2)" causality="parameter" variability="fixed">
			<Real start="0" unit="N.m"/>
		</ScalarVariable>
		<ScalarVariable name="actuator_stuck_B[3]" valueReference="32" description="torque of the failed actuators, body frame (component 3)" causality="parameter" variability="fixed">
			<Real start="0" unit="N.m"/>
		</ScalarVariable>
		<ScalarVariable name="torque_bias_B[1]" valueReference="33" description="actuator bias added to torque_B before failure (component 1)" causality="parameter" variability="fixed">
			<Real start="0" unit="N.m"/>
		</ScalarVariable>
		<ScalarVariable name="torque_bias_B[2]" valueReference="34" description="actuator bias added to torque_B before failure (component 2)" causality="parameter" variability="fixed">
			<Real start="0" unit="N.m"/>
		</ScalarVariable>
		<ScalarVariable name="torque_bias_B[3]" valueReference="35" description="actuator bias added to torque_B before failure (component 3)" causality="parameter" variability="fixed">
			<Real start="0" unit="N.m"/>
		</ScalarVariable>
		<ScalarVariable name="torque_applied_B[1]" valueReference="36" description="torque the actuators apply over the next step, body frame (component 1)" causality="output" variability="continuous" initial="exact">
			<Real start="0" unit="N.m"/>
		</ScalarVariable>
		<ScalarVariable name="torque_applied_B[2]" valueReference="37" description="torque the actuators apply over the next step, body frame (component 2)" causality="output" variability="continuous" initial="exact">
			<Real start="0" unit="N.m"/>
		</ScalarVariable>
		<ScalarVariable name="torque_applied_B[3]" valueReference="38" description="torque the actuators apply over the next step, body frame (component 3)" causality="output" variability="continuous" initial="exact">
			<Real start="0" unit="N.m"/>
		</ScalarVariable>
	</ModelVariables>
	<ModelStructure>
		<Outputs>
			<Unknown index="23" dependencies=""/>
			<Unknown index="24" dependencies=""/>
			<Unknown index="25" dependencies=""/>
			<Unknown index="26" dependencies=""/>
			<Unknown index="27" dependencies=""/>
			<Unknown index="28" dependencies=""/>
			<Unknown index="29" dependencies=""/>
			<Unknown index="37" dependencies="20 21 22" dependenciesKind="dependent dependent dependent"/>
			<Unknown index="38" dependencies="20 21 22" dependenciesKind="dependent dependent dependent"/>
			<Unknown index="39" dependencies="20 21 22" dependenciesKind="dependent dependent dependent"/>
		</Outputs>
	</ModelStructure>
</fmiModelDescription>
