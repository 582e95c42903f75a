<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="counter" guid="{5d0c2a51-7e1b-4f3a-9c8d-2b6e4f1a0c77}"
  description="Integer, Boolean and Enumeration ports, a stop request, misbehaviours; hand-written C"
  generationTool="hand-written" variableNamingConvention="structured">
  <CoSimulation modelIdentifier="counter" canHandleVariableCommunicationStepSize="true"/>
  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <TypeDefinitions>
    <SimpleType name="Mode">
      <Enumeration>
        <Item name="slow" value="1"/>
        <Item name="medium" value="2"/>
        <Item name="fast" value="3"/>
      </Enumeration>
    </SimpleType>
  </TypeDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.01"/>
  <ModelVariables>
    <ScalarVariable name="u" valueReference="0" causality="input" variability="continuous">
      <Real start="0"/>
    </ScalarVariable>
    <ScalarVariable name="y" valueReference="1" causality="output" variability="continuous" initial="exact" description="integral of u">
      <Real start="0"/>
    </ScalarVariable>
    <ScalarVariable name="stop_at" valueReference="2" causality="parameter" variability="fixed" initial="exact" description="asks to end the simulation after this time">
      <Real start="1e300" unit="s"/>
    </ScalarVariable>
    <ScalarVariable name="misbehave_at" valueReference="3" causality="parameter" variability="fixed" initial="exact">
      <Real start="1e300" unit="s"/>
    </ScalarVariable>
    <ScalarVariable name="n" valueReference="0" causality="input" variability="discrete">
      <Integer start="0"/>
    </ScalarVariable>
    <ScalarVariable name="twice_n" valueReference="1" causality="output" variability="discrete" initial="calculated" description="2 n">
      <Integer/>
    </ScalarVariable>
    <ScalarVariable name="steps" valueReference="2" causality="output" variability="discrete" initial="exact" description="steps taken">
      <Integer start="0"/>
    </ScalarVariable>
    <ScalarVariable name="misbehave" valueReference="3" causality="parameter" variability="fixed" initial="exact" description="0 none, 1 segfault, 2 _exit(0), 3 hang, 4 abort, 5 payload">
      <Integer start="0"/>
    </ScalarVariable>
    <ScalarVariable name="mode" valueReference="4" causality="input" variability="discrete">
      <Enumeration declaredType="Mode" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="next_mode" valueReference="5" causality="output" variability="discrete" initial="calculated">
      <Enumeration declaredType="Mode"/>
    </ScalarVariable>
    <ScalarVariable name="on" valueReference="0" causality="input" variability="discrete">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="off" valueReference="1" causality="output" variability="discrete" initial="calculated" description="not on">
      <Boolean/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies=""/>
      <Unknown index="6" dependencies="5"/>
      <Unknown index="7" dependencies=""/>
      <Unknown index="10" dependencies="9"/>
      <Unknown index="12" dependencies="11"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="6" dependencies="5"/>
      <Unknown index="10" dependencies="9"/>
      <Unknown index="12" dependencies="11"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
