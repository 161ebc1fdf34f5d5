<?xml version="1.0"?>
<!-- motionbase flight: Cessna 172 (JSBSim c172x) in cruise at 4000 ft through moderate turbulence
     (MIL-F-8785C / Tustin model, 18 kt at 20 ft, severity 3), with a left turn and a descent to
     3000 ft. Exercises every cueing channel with broadband content.
     Run it by name with the flight command of motionbase (option jsbsim). -->
<runscript xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
    xsi:noNamespaceSchemaLocation="http://jsbsim.sf.net/JSBSimScript.xsd"
    name="motionbase: C172 cruise in turbulence, a turn and a descent">
  <use aircraft="c172x" initialize="reset01"/>
  <run start="0.0" end="120" dt="0.00833333333333333333">
    <property value="3.49"> guidance/specified-heading-rad </property>
    <property value="1"> guidance/heading-selector-switch </property>
    <property value="202"> simulation/randomseed </property>

    <event name="engine running and trim">
      <condition> simulation/sim-time-sec ge 0.0 </condition>
      <set name="propulsion/set-running" value="-1"/>
      <set name="fcs/throttle-cmd-norm" value="0.75"/>
      <set name="fcs/mixture-cmd-norm" value="0.9"/>
      <set name="simulation/do_simple_trim" value="1"/>
    </event>
    <event name="autopilot">
      <condition> simulation/sim-time-sec ge 0.5 </condition>
      <set name="ap/altitude_setpoint" value="4000.0"/>
      <set name="ap/altitude_hold" value="1"/>
      <set name="ap/roll-attitude-mode" value="1"/>
      <set name="ap/autopilot-roll-on" value="1"/>
    </event>
    <event name="turbulence">
      <condition> simulation/sim-time-sec ge 10.0 </condition>
      <set name="atmosphere/turb-type" value="3"/>
      <set name="atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps" value="30"/>
      <set name="atmosphere/turbulence/milspec/severity" value="3"/>
    </event>
    <event name="turn left">
      <condition> simulation/sim-time-sec ge 40.0 </condition>
      <set name="guidance/specified-heading-rad" value="2.40"/>
    </event>
    <event name="descend">
      <condition> simulation/sim-time-sec ge 75.0 </condition>
      <set name="ap/altitude_setpoint" value="3000.0"/>
      <set name="fcs/throttle-cmd-norm" value="0.45"/>
    </event>
  </run>
</runscript>
