<?xml version="1.0"?>
<!--
  The rotating WGS84 Earth, for the JSBSim plant's `aircraft.planet = "wgs84"`
  (xrae_jsbsim/plants/jsbsim_plant.py loads it over the aircraft file's test
  planet). The numbers are JSBSim 1.3's own defaults (FGInertial's constructor:
  what JSBSim flies when an aircraft file has no <planet>), which are the WGS84
  defining constants: a = 6378137 m, 1/f = 298.257223563, omega = 7.292115e-5
  rad/s, GM = 3.986004418e14 m^3/s^2, with J2 = 1.0826266836e-3. [template: WGS84]
  The native plant always flies the flat Earth of the test planet.
-->
<planet name="WGS84">
  <semimajor_axis unit="FT"> 20925646.32546 </semimajor_axis>
  <semiminor_axis unit="FT"> 20855486.5951 </semiminor_axis>
  <rotation_rate unit="RAD/SEC"> 0.00007292115 </rotation_rate>
  <GM unit="FT3/SEC2"> 14.0764417572E15 </GM>
  <J2> 1.0826266836E-03 </J2>
</planet>
