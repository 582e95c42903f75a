<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="gears" guid="{6a1f0c2e-3b4d-4e5f-8a9b-0c1d2e3f4a51}"
  description="A level driven by discrete inputs, keeping FMI's modes; hand-written C, model exchange"
  generationTool="hand-written" numberOfEventIndicators="1">
  <ModelExchange modelIdentifier="gears" completedIntegratorStepNotNeeded="false"/>
  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <ModelVariables>
    <ScalarVariable name="x" valueReference="0" causality="output" variability="continuous" initial="exact">
      <Real start="0"/>
    </ScalarVariable>
    <ScalarVariable name="der(x)" valueReference="1" causality="local" variability="continuous" initial="calculated">
      <Real derivative="1"/>
    </ScalarVariable>
    <ScalarVariable name="u" valueReference="2" causality="input" variability="continuous" description="continuous inflow">
      <Real start="0"/>
    </ScalarVariable>
    <ScalarVariable name="rate" valueReference="3" causality="input" variability="discrete" description="inflow per gear">
      <Real start="1"/>
    </ScalarVariable>
    <ScalarVariable name="stop_at" valueReference="4" causality="parameter" variability="fixed" initial="exact">
      <Real start="1e300" unit="s"/>
    </ScalarVariable>
    <ScalarVariable name="x_stop" valueReference="5" causality="parameter" variability="fixed" initial="exact">
      <Real start="1e300"/>
    </ScalarVariable>
    <ScalarVariable name="events" valueReference="6" causality="output" variability="discrete" initial="exact">
      <Real start="0"/>
    </ScalarVariable>
    <ScalarVariable name="gear" valueReference="0" causality="input" variability="discrete">
      <Integer start="1"/>
    </ScalarVariable>
    <ScalarVariable name="gear_out" valueReference="1" causality="output" variability="discrete" initial="calculated">
      <Integer/>
    </ScalarVariable>
    <ScalarVariable name="on" valueReference="0" causality="input" variability="discrete">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="on_out" valueReference="1" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1" dependencies=""/>
      <Unknown index="7" dependencies=""/>
      <Unknown index="9" dependencies="8"/>
      <Unknown index="11" dependencies="10"/>
    </Outputs>
    <Derivatives>
      <Unknown index="2" dependencies="3 4 8 10"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="2" dependencies="3 4 8 10"/>
      <Unknown index="9" dependencies="8"/>
      <Unknown index="11" dependencies="10"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
