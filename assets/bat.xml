<!--
  nac_robot: a wood baseball bat, 0.84 m (33 in) and 0.90 kg (32 oz), held in the hand.

  Frame: the model origin is the grip point, 0.08 m from the knob end; the bat's long axis is +x.
  knob end x = -0.08, barrel end x = +0.76 [m].

  Mass properties are given explicitly (<inertial>), from measured wood bats (Cross, "Physics of
  Baseball & Softball", 2011, ch. 9; Nathan, "Characterizing the performance of baseball bats",
  Am. J. Phys. 71, 2003): balance point 0.56 m from the knob, moment of inertia about the centre of
  mass I_cm = 0.045 kg m^2, hence about the knob I_knob = I_cm + m 0.56^2 = 0.327 kg m^2 and about
  the standard 6-inch (0.1524 m) pivot 0.195 kg m^2 (measured wood bats: 0.18-0.22 kg m^2).
  Roll inertia about the long axis ~ m r^2 / 2 with an effective radius of 0.025 m.

  Geometry (for collision and display): knob, handle (r 12 mm), taper, barrel (r 33 mm, the
  2.6 in maximum barrel diameter of the rules). The sweet spot, where a hit gives the highest
  exit speed, is 0.16 m from the barrel end (Cross 2011: 0.13-0.18 m).

  Contact with the ball is governed by the `ball_bat` pair class of scene.xml (its explicit
  pairs are added by nac_robot.tball.world), so that the bat-ball coefficient of restitution and
  the contact's onset are set in one place.
-->
<mujoco model="bat">
  <compiler angle="radian"/>

  <default>
    <default class="bat">
      <geom contype="2" conaffinity="5" condim="3" friction="0.5 0.005 0.0001" group="1"
            rgba="0.76 0.6 0.42 1"/>
    </default>
  </default>

  <worldbody>
    <body name="bat" childclass="bat" gravcomp="1">
      <inertial pos="0.48 0 0" mass="0.90" diaginertia="0.00028 0.045 0.045"/>
      <geom name="knob" type="cylinder" fromto="-0.08 0 0 -0.07 0 0" size="0.018"/>
      <geom name="handle" type="capsule" fromto="-0.07 0 0 0.22 0 0" size="0.012"/>
      <geom name="taper" type="capsule" fromto="0.22 0 0 0.40 0 0" size="0.022"/>
      <geom name="barrel" type="capsule" fromto="0.40 0 0 0.727 0 0" size="0.033"/>
      <site name="sweet_spot" pos="0.60 0 0" size="0.008" rgba="1 0 0 1"/>
      <site name="barrel_end" pos="0.76 0 0" size="0.006" rgba="0 0 1 1"/>
    </body>
  </worldbody>
</mujoco>
