<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="gears3"
  instantiationToken="{c3d9e1f2-0a4b-4c5d-9e8f-7a6b5c4d3e21}"
  description="Three levels driven by discrete inputs, array states, keeping FMI's modes; hand-written C, FMI 3.0"
  generationTool="hand-written">
  <ModelExchange modelIdentifier="gears3"/>
  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float64 name="x" valueReference="1" causality="output" variability="continuous" initial="exact" start="0 0 0" description="the levels">
      <Dimension start="3"/>
    </Float64>
    <Float64 name="der(x)" valueReference="2" causality="local" variability="continuous" initial="calculated" derivative="1">
      <Dimension start="3"/>
    </Float64>
    <Float64 name="u" valueReference="3" causality="input" variability="continuous" start="0" description="continuous inflow"/>
    <Float64 name="rate" valueReference="4" causality="input" variability="discrete" start="1" description="inflow per gear"/>
    <Float64 name="stop_at" valueReference="5" causality="parameter" variability="fixed" start="1e300" unit="s"/>
    <Float64 name="x_stop" valueReference="6" causality="parameter" variability="fixed" start="1e300"/>
    <Float64 name="events" valueReference="7" causality="output" variability="discrete" initial="exact" start="0"/>
    <Int32 name="gear" valueReference="8" causality="input" variability="discrete" start="1"/>
    <Int32 name="gear_out" valueReference="9" causality="output" variability="discrete" initial="calculated"/>
    <Boolean name="on" valueReference="10" causality="input" variability="discrete" start="false"/>
    <Boolean name="on_out" valueReference="11" causality="output" variability="discrete" initial="calculated"/>
    <Float64 name="z" valueReference="12" causality="local" variability="continuous" initial="calculated" description="x - x_stop">
      <Dimension start="3"/>
    </Float64>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="1" dependencies=""/>
    <Output valueReference="7" dependencies=""/>
    <Output valueReference="9" dependencies="8"/>
    <Output valueReference="11" dependencies="10"/>
    <ContinuousStateDerivative valueReference="2" dependencies="3 4 8 10"/>
    <InitialUnknown valueReference="2" dependencies="3 4 8 10"/>
    <InitialUnknown valueReference="9" dependencies="8"/>
    <InitialUnknown valueReference="11" dependencies="10"/>
    <EventIndicator valueReference="12" dependencies="1"/>
  </ModelStructure>
</fmiModelDescription>
