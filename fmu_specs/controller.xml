<?xml version="1.0" encoding="UTF-8"?>
<!-- Interface spec of the controller component kind: every controller component, native or FMU,
     must have these ports with this causality, type and unit (more ports are allowed). -->
<fmiModelDescription fmiVersion="2.0" modelName="controller" guid="{d44fd81b-3951-52bf-8ca7-96d552f62376}" description="Balance controller: filtered state in, 10 joint targets out" generationTool="nao-balance-harness" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="controller" canHandleVariableCommunicationStepSize="true"/>
  <UnitDefinitions>
    <Unit name="Hz"/>
    <Unit name="N"/>
    <Unit name="m"/>
    <Unit name="rad"/>
    <Unit name="rad/s"/>
    <Unit name="s"/>
  </UnitDefinitions>
  <ModelVariables>
    <!-- index 1 -->
    <ScalarVariable name="cop_x" valueReference="0" causality="input" variability="continuous" description="filtered CoP x, platform frame">
      <Real start="0.0" unit="m"/>
    </ScalarVariable>
    <!-- index 2 -->
    <ScalarVariable name="cop_y" valueReference="1" causality="input" variability="continuous" description="filtered CoP y, platform frame">
      <Real start="0.0" unit="m"/>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="q_ap" valueReference="2" causality="input" variability="continuous" description="filtered ankle pitch angle">
      <Real start="0.0" unit="rad"/>
    </ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="qd_ap" valueReference="3" causality="input" variability="continuous" description="filtered ankle pitch rate">
      <Real start="0.0" unit="rad/s"/>
    </ScalarVariable>
    <!-- index 5 -->
    <ScalarVariable name="q_ar" valueReference="4" causality="input" variability="continuous" description="filtered ankle roll angle">
      <Real start="0.0" unit="rad"/>
    </ScalarVariable>
    <!-- index 6 -->
    <ScalarVariable name="qd_ar" valueReference="5" causality="input" variability="continuous" description="filtered ankle roll rate">
      <Real start="0.0" unit="rad/s"/>
    </ScalarVariable>
    <!-- index 7 -->
    <ScalarVariable name="cop_valid" valueReference="6" causality="input" variability="discrete" description="whether the CoP is defined this step">
      <Boolean start="false"/>
    </ScalarVariable>
    <!-- index 8 -->
    <ScalarVariable name="cop_x_desired" valueReference="7" causality="parameter" variability="fixed" description="desired CoP x (measured standing, no disturbance)">
      <Real start="0.0" unit="m"/>
    </ScalarVariable>
    <!-- index 9 -->
    <ScalarVariable name="cop_y_desired" valueReference="8" causality="parameter" variability="fixed" description="desired CoP y (measured standing, no disturbance)">
      <Real start="0.0" unit="m"/>
    </ScalarVariable>
    <!-- index 10 -->
    <ScalarVariable name="seed" valueReference="9" causality="parameter" variability="fixed" description="random seed of a stochastic controller">
      <Integer start="0" min="0"/>
    </ScalarVariable>
    <!-- index 11 -->
    <ScalarVariable name="target_LHipRoll" valueReference="10" causality="output" variability="continuous" description="joint target of LHipRoll">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- index 12 -->
    <ScalarVariable name="target_LHipPitch" valueReference="11" causality="output" variability="continuous" description="joint target of LHipPitch">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- index 13 -->
    <ScalarVariable name="target_LKneePitch" valueReference="12" causality="output" variability="continuous" description="joint target of LKneePitch">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- index 14 -->
    <ScalarVariable name="target_LAnklePitch" valueReference="13" causality="output" variability="continuous" description="joint target of LAnklePitch">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- index 15 -->
    <ScalarVariable name="target_LAnkleRoll" valueReference="14" causality="output" variability="continuous" description="joint target of LAnkleRoll">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- index 16 -->
    <ScalarVariable name="target_RHipRoll" valueReference="15" causality="output" variability="continuous" description="joint target of RHipRoll">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- index 17 -->
    <ScalarVariable name="target_RHipPitch" valueReference="16" causality="output" variability="continuous" description="joint target of RHipPitch">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- index 18 -->
    <ScalarVariable name="target_RKneePitch" valueReference="17" causality="output" variability="continuous" description="joint target of RKneePitch">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- index 19 -->
    <ScalarVariable name="target_RAnklePitch" valueReference="18" causality="output" variability="continuous" description="joint target of RAnklePitch">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- index 20 -->
    <ScalarVariable name="target_RAnkleRoll" valueReference="19" causality="output" variability="continuous" description="joint target of RAnkleRoll">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- index 21 -->
    <ScalarVariable name="action_pitch" valueReference="20" causality="output" variability="continuous" description="last ankle-pitch action (0 if none)">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- index 22 -->
    <ScalarVariable name="action_roll" valueReference="21" causality="output" variability="continuous" description="last ankle-roll action (0 if none)">
      <Real unit="rad"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="11"/>
      <Unknown index="12"/>
      <Unknown index="13"/>
      <Unknown index="14"/>
      <Unknown index="15"/>
      <Unknown index="16"/>
      <Unknown index="17"/>
      <Unknown index="18"/>
      <Unknown index="19"/>
      <Unknown index="20"/>
      <Unknown index="21"/>
      <Unknown index="22"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="11"/>
      <Unknown index="12"/>
      <Unknown index="13"/>
      <Unknown index="14"/>
      <Unknown index="15"/>
      <Unknown index="16"/>
      <Unknown index="17"/>
      <Unknown index="18"/>
      <Unknown index="19"/>
      <Unknown index="20"/>
      <Unknown index="21"/>
      <Unknown index="22"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
