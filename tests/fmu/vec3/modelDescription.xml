<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="vec3"
  instantiationToken="{7b1e9c3d-4a5f-4e2b-8d6c-1f0a9e8d7c65}"
  description="Array variables, Int32 and Boolean ports, a stop request; hand-written C, FMI 3.0"
  generationTool="hand-written" variableNamingConvention="structured">
  <CoSimulation modelIdentifier="vec3" canHandleVariableCommunicationStepSize="true"/>
  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <UInt64 name="n" valueReference="1" causality="structuralParameter" variability="fixed" start="2" description="size of y"/>
    <Float64 name="u" valueReference="2" causality="input" variability="continuous" start="0 0 0" description="three inputs">
      <Dimension start="3"/>
    </Float64>
    <Float64 name="y" valueReference="3" causality="output" variability="continuous" initial="calculated" description="sum of u, time">
      <Dimension valueReference="1"/>
    </Float64>
    <Float64 name="stop_at" valueReference="4" causality="parameter" variability="fixed" start="1e300" unit="s"/>
    <Int32 name="k" valueReference="5" causality="input" variability="discrete" start="0"/>
    <Int32 name="twice_k" valueReference="6" causality="output" variability="discrete" initial="calculated"/>
    <Boolean name="flag" valueReference="7" causality="input" variability="discrete" start="false"/>
    <Boolean name="not_flag" valueReference="8" causality="output" variability="discrete" initial="calculated"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="3" dependencies="2"/>
    <Output valueReference="6" dependencies="5"/>
    <Output valueReference="8" dependencies="7"/>
    <InitialUnknown valueReference="3" dependencies="2"/>
    <InitialUnknown valueReference="6" dependencies="5"/>
    <InitialUnknown valueReference="8" dependencies="7"/>
  </ModelStructure>
</fmiModelDescription>
