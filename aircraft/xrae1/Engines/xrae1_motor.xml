<?xml version="1.0"?>
<!--
  X-RAE1 propulsion, as JSBSim sees it.

  JSBSim's electric engine driving a direct thruster delivers a thrust force
  (lbf) equal to power-hp * 550 * throttle-pos: so "power" below is a scale
  for thrust, not a shaft power. It is chosen so that full throttle gives the
  thrust the X-RAE1 data asks for:
      thrust [N] = throttle * power-W / 745.7 * 550 * 4.4482216152605
  independent of airspeed, as identified from model (3) (see docs/aircraft.md).
  This is the one home of the X-RAE1's maximum thrust: the native plant reads
  it from here. Origin: derived from (3), X_dT = 1.444 m/s^2 per unit throttle
  times the mass. Written by `xrae-jsbsim identify`; do not edit by hand.
-->
<electric_engine name="xrae1_motor">
  <power unit="WATTS"> 4.841444034 </power>
</electric_engine>
