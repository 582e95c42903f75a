<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="lag" guid="{8c4e810f-3df3-4a00-8276-176fa3c9f000}"
  description="First-order lag T dy/dt = k u - y, hand-written C" generationTool="hand-written"
  numberOfEventIndicators="0" variableNamingConvention="structured">
  <ModelExchange modelIdentifier="lag"/>
  <CoSimulation modelIdentifier="lag" canHandleVariableCommunicationStepSize="true"/>
  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="1/s"><BaseUnit s="-1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="2" stepSize="0.01"/>
  <ModelVariables>
    <ScalarVariable name="u" valueReference="0" causality="input" variability="continuous" description="input">
      <Real start="0"/>
    </ScalarVariable>
    <ScalarVariable name="y" valueReference="1" causality="output" variability="continuous" initial="exact" description="lag output">
      <Real start="0"/>
    </ScalarVariable>
    <ScalarVariable name="e" valueReference="2" causality="output" variability="continuous" initial="calculated" description="k u - y">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="T" valueReference="3" causality="parameter" variability="fixed" initial="exact" description="time constant">
      <Real start="0.5" unit="s"/>
    </ScalarVariable>
    <ScalarVariable name="k" valueReference="4" causality="parameter" variability="fixed" initial="exact" description="gain">
      <Real start="1"/>
    </ScalarVariable>
    <ScalarVariable name="fail_at" valueReference="5" causality="parameter" variability="fixed" initial="exact" description="doStep fails from this time on">
      <Real start="1e300" unit="s"/>
    </ScalarVariable>
    <ScalarVariable name="der(y)" valueReference="6" causality="local" variability="continuous" initial="calculated">
      <Real derivative="2"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies=""/>
      <Unknown index="3" dependencies="1 2"/>
    </Outputs>
    <Derivatives>
      <Unknown index="7" dependencies="1 2"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="3" dependencies="1 2"/>
      <Unknown index="7" dependencies="1 2"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
