<?xml version="1.0"?>
<!-- motionbase flight: Cessna 172 (JSBSim c172x) take-off from rest, climb, a right turn and a
     turn back. Exercises every cueing channel: the take-off run (fx), rotation and climb (q, fz),
     rolling into and out of the turns (p, fy) and the turn itself (r).
     Run it by name with the flight command of motionbase (option jsbsim). -->
<runscript xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
    xsi:noNamespaceSchemaLocation="http://jsbsim.sf.net/JSBSimScript.xsd"
    name="motionbase: C172 take-off, climb and turns">
  <use aircraft="c172x" initialize="reset00"/>
  <run start="0.0" end="200" dt="0.00833333333333333333">
    <property value="1"> fcs/left-brake-cmd-norm </property>
    <property value="1"> fcs/right-brake-cmd-norm </property>
    <property value="1"> fcs/center-brake-cmd-norm </property>
    <property value="0.0"> guidance/specified-heading-rad </property>
    <property value="1"> guidance/heading-selector-switch </property>
    <property value="101"> simulation/randomseed </property>

    <event name="engine">
      <condition> simulation/sim-time-sec ge 0.25 </condition>
      <set name="fcs/throttle-cmd-norm" value="1.0" action="FG_RAMP" tc="1.0"/>
      <set name="propulsion/magneto_cmd" value="3"/>
      <set name="propulsion/starter_cmd" value="1"/>
      <set name="ap/roll-attitude-mode" value="0"/>
      <set name="ap/autopilot-roll-on" value="1"/>
    </event>
    <event name="brakes off">
      <condition> simulation/sim-time-sec ge 4.0 </condition>
      <set name="fcs/left-brake-cmd-norm" value="0"/>
      <set name="fcs/right-brake-cmd-norm" value="0"/>
      <set name="fcs/center-brake-cmd-norm" value="0"/>
      <set name="fcs/flap-cmd-norm" value="0.33"/>
    </event>
    <event name="rotate">
      <condition> velocities/vc-kts ge 55 </condition>
      <set name="ap/altitude_setpoint" value="1200.0"/>
      <set name="ap/altitude_hold" value="1"/>
    </event>
    <event name="flaps up and turn right">
      <condition> position/h-agl-ft ge 500 </condition>
      <set name="fcs/flap-cmd-norm" value="0"/>
      <set name="guidance/specified-heading-rad" value="1.20"/>
      <set name="ap/roll-attitude-mode" value="1"/>
    </event>
    <event name="turn back">
      <condition> simulation/sim-time-sec ge 140 </condition>
      <set name="guidance/specified-heading-rad" value="0.0"/>
    </event>
  </run>
</runscript>
