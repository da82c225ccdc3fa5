<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="stair"
    guid="{0b4a2c62-7a34-4c1e-9d0c-5b1f1a2c3d01}" description="counter that terminates the simulation"
    generationTool="nao-balance-harness tests" variableNamingConvention="flat"
    numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="stair" canHandleVariableCommunicationStepSize="true"/>
  <LogCategories>
    <Category name="logStatusError"/>
  </LogCategories>
  <ModelVariables>
    <ScalarVariable name="counter" valueReference="0" causality="output" variability="discrete"
        initial="exact">
      <Integer start="1"/>
    </ScalarVariable>
    <ScalarVariable name="terminate_at" valueReference="1" causality="parameter"
        variability="fixed">
      <Integer start="10"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1" dependencies=""/>
    </Outputs>
  </ModelStructure>
</fmiModelDescription>
