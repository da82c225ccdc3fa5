<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="feedthrough"
    guid="{0b4a2c62-7a34-4c1e-9d0c-5b1f1a2c3d02}" description="outputs equal to inputs"
    generationTool="nao-balance-harness tests" variableNamingConvention="flat"
    numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="feedthrough" canHandleVariableCommunicationStepSize="true"/>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
  </UnitDefinitions>
  <TypeDefinitions>
    <SimpleType name="Option">
      <Enumeration>
        <Item name="first" value="1"/>
        <Item name="second" value="2"/>
        <Item name="third" value="3"/>
      </Enumeration>
    </SimpleType>
  </TypeDefinitions>
  <LogCategories>
    <Category name="logStatusError"/>
  </LogCategories>
  <ModelVariables>
    <ScalarVariable name="real_in" valueReference="0" causality="input" variability="continuous">
      <Real start="0" unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="real_out" valueReference="1" causality="output" variability="continuous">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="fixed_parameter" valueReference="2" causality="parameter"
        variability="fixed">
      <Real start="0"/>
    </ScalarVariable>
    <ScalarVariable name="tunable_parameter" valueReference="3" causality="parameter"
        variability="tunable">
      <Real start="0"/>
    </ScalarVariable>
    <ScalarVariable name="int_in" valueReference="0" causality="input" variability="discrete">
      <Integer start="0"/>
    </ScalarVariable>
    <ScalarVariable name="int_out" valueReference="1" causality="output" variability="discrete">
      <Integer/>
    </ScalarVariable>
    <ScalarVariable name="enum_in" valueReference="2" causality="input" variability="discrete">
      <Enumeration declaredType="Option" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="enum_out" valueReference="3" causality="output" variability="discrete">
      <Enumeration declaredType="Option"/>
    </ScalarVariable>
    <ScalarVariable name="bool_in" valueReference="0" causality="input" variability="discrete">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="bool_out" valueReference="1" causality="output" variability="discrete">
      <Boolean/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies="1" dependenciesKind="constant"/>
      <Unknown index="6" dependencies="5" dependenciesKind="constant"/>
      <Unknown index="8" dependencies="7" dependenciesKind="constant"/>
      <Unknown index="10" dependencies="9" dependenciesKind="constant"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="2" dependencies="1"/>
      <Unknown index="6" dependencies="5"/>
      <Unknown index="8" dependencies="7"/>
      <Unknown index="10" dependencies="9"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
