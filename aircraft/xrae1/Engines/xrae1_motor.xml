<?xml version="1.0"?>
<!--
  X-RAE1 motor, as JSBSim sees it: it carries the throttle and nothing else.

  JSBSim's throttle properties (fcs/throttle-cmd-norm, fcs/throttle-pos-norm)
  and its trimmer need an engine, so the aircraft keeps one; its power is 0,
  so it gives no thrust. The X-RAE1's thrust is the propeller force of the
  aircraft file's <external_reactions> (a C_T(J) table, docs/aircraft.md,
  "Propeller"), which both plants evaluate. [assumed]
-->
<electric_engine name="xrae1_motor">
  <power unit="WATTS"> 0.0 </power>
</electric_engine>
