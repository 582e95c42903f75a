<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="lag3"
  instantiationToken="{0f4a3f8e-9d2b-4c7e-b1a0-5e6f7a8b9c03}"
  description="First-order lag T dy/dt = k u - y, hand-written C, FMI 3.0" generationTool="hand-written">
  <ModelExchange modelIdentifier="lag3"/>
  <CoSimulation modelIdentifier="lag3" canHandleVariableCommunicationStepSize="true"/>
  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="2" stepSize="0.01"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float64 name="u" valueReference="1" causality="input" variability="continuous" start="0" description="input"/>
    <Float64 name="y" valueReference="2" causality="output" variability="continuous" initial="exact" start="0" description="lag output"/>
    <Float64 name="e" valueReference="3" causality="output" variability="continuous" initial="calculated" description="k u - y"/>
    <Float64 name="T" valueReference="4" causality="parameter" variability="fixed" start="0.5" unit="s" description="time constant"/>
    <Float64 name="k" valueReference="5" causality="parameter" variability="fixed" start="1" description="gain"/>
    <Float64 name="fail_at" valueReference="6" causality="parameter" variability="fixed" start="1e300" unit="s"/>
    <Float64 name="der(y)" valueReference="7" causality="local" variability="continuous" initial="calculated" derivative="2"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="2" dependencies=""/>
    <Output valueReference="3" dependencies="1 2"/>
    <ContinuousStateDerivative valueReference="7" dependencies="1 2"/>
    <InitialUnknown valueReference="3" dependencies="1 2"/>
    <InitialUnknown valueReference="7" dependencies="1 2"/>
  </ModelStructure>
</fmiModelDescription>
