<!--
  nac_robot: a 7-DOF anthropomorphic arm (3-DOF shoulder, 1-DOF elbow, 3-DOF wrist).

  Frame: the model's origin is the shoulder centre. With every joint at 0 the arm points straight
  along +x of this frame; the scene attaches it to a pedestal site whose frame is chosen so that +x
  points from the shoulder towards the tee. All angles in [rad], lengths in [m], masses in [kg].

  Kinematics (human-like proportions, Barrett WAM / SARCOS Master Arm class):
    shoulder_yaw   (z)   the horizontal swing axis          upper arm  0.30 m (human ~0.30-0.33 m)
    shoulder_pitch (y)   + lowers the arm                    forearm    0.28 m (human ~0.26-0.28 m)
    shoulder_roll  (x)   upper-arm twist                     hand       0.08 m wrist -> grip site
    elbow          (-z)  + flexes the forearm backwards, against the positive swing direction
    wrist_roll     (x)   forearm twist
    wrist_pitch    (y)   + tips the bat down
    wrist_yaw      (-z)  + cocks the bat backwards (the wrist "hinge" of a batter)

  Link masses follow a ~75 kg adult (Winter, "Biomechanics and Motor Control of Human Movement",
  table 4.1: upper arm 2.8 %, forearm 1.6 %, hand 0.6 % of body mass -> 2.1, 1.2, 0.45 kg), plus
  light motor housings (0.3-0.5 kg) for the zero-length shoulder/wrist links of a robot. Inertias
  are those of solid cylinders of the link's length and radius (I = m(3r^2+L^2)/12, m r^2/2).

  Drives: position (PD) servos, one per joint (see <actuator>), with gravity compensation routed
  through the joint's actuator (actuatorgravcomp) so that the compensation torque counts against the
  same torque limit (actuatorfrcrange), as on a real robot where it is a motor command too.
  Torque limits: WAM peak joint torques are ~ 90-150 N m (shoulder), ~ 50-60 N m (elbow) and
  ~ 10-30 N m (wrist); a human adult produces ~ 80-120 N m shoulder, ~ 60-80 N m elbow flexion and
  ~ 10-20 N m at the wrist. Armature: reflected rotor inertia N^2 J_rotor of geared drives
  (N ~ 20-40, J_rotor ~ 0.5-1e-4 kg m^2), i.e. a few 1e-2 kg m^2 at the shoulder, less distally.
  Damping: viscous friction of the transmission, 0.2-2 N m s/rad.
-->
<mujoco model="arm">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="arm">
      <!-- Collision groups (see scene.xml): robot geoms have contype 2 and collide with the
           static world (bit 1) and the ball (bit 4), never with themselves. -->
      <geom contype="2" conaffinity="5" condim="3" friction="0.8 0.005 0.0001" rgba="0.55 0.58 0.62 1"
            group="1"/>
      <joint type="hinge" limited="true" actuatorgravcomp="true"/>
      <position ctrllimited="false" forcelimited="false"/>
      <default class="shoulder">
        <joint damping="2.0" armature="0.05" actuatorfrcrange="-150 150"/>
        <!-- kp 1000 N m/rad, kv 50 N m s/rad: with the swing inertia about the shoulder of
             ~2 kg m^2 (arm + bat outstretched) the closed loop has a natural frequency of
             ~22 rad/s (3.6 Hz) and damping ratio ~0.55: the WAM/SARCOS bandwidth of a few Hz. -->
        <position kp="1000" kv="50"/>
      </default>
      <default class="shoulder_roll">
        <joint damping="1.0" armature="0.02" actuatorfrcrange="-80 80"/>
        <position kp="400" kv="15"/>
      </default>
      <default class="elbow">
        <!-- Elbow: inertia of forearm + hand + bat about the elbow ~0.8 kg m^2; kp 500, kv 25 gives
             ~25 rad/s, damping ratio ~0.6. Limit 70 N m (human elbow flexion ~ 60-80 N m). -->
        <joint damping="1.0" armature="0.02" actuatorfrcrange="-70 70"/>
        <position kp="500" kv="25"/>
      </default>
      <default class="wrist_roll">
        <!-- Rolling about the bat's long axis meets only ~2e-3 kg m^2 (bat + hand). -->
        <joint damping="0.2" armature="0.005" actuatorfrcrange="-20 20"/>
        <position kp="40" kv="1"/>
      </default>
      <default class="wrist">
        <!-- Wrist pitch/yaw carry the bat: ~0.33 kg m^2 about the wrist; kp 80 gives ~16 rad/s,
             kv 5 damping ratio ~0.5. Limit 25 N m (WAM wrist ~ 10-30 N m). -->
        <joint damping="0.2" armature="0.005" actuatorfrcrange="-25 25"/>
        <position kp="80" kv="5"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base" childclass="arm">
      <geom name="base_housing" type="cylinder" size="0.07 0.06" rgba="0.25 0.27 0.3 1"/>

      <body name="shoulder_yaw_link" gravcomp="1">
        <joint name="shoulder_yaw" class="shoulder" axis="0 0 1" range="-2.6 2.6"/>
        <inertial pos="0 0 0" mass="0.5" diaginertia="0.0012 0.0012 0.0010"/>
        <geom name="shoulder_yaw_housing" type="sphere" size="0.06"/>

        <body name="shoulder_pitch_link" gravcomp="1">
          <joint name="shoulder_pitch" class="shoulder" axis="0 1 0" range="-1.9 1.9"/>
          <inertial pos="0 0 0" mass="0.5" diaginertia="0.0010 0.0012 0.0012"/>

          <body name="upper_arm" gravcomp="1">
            <joint name="shoulder_roll" class="shoulder_roll" axis="1 0 0" range="-2.8 2.8"/>
            <!-- 2.1 kg cylinder, r = 0.045 m, L = 0.30 m, centre of mass at 45 % of its length. -->
            <inertial pos="0.135 0 0" mass="2.1" diaginertia="0.0021 0.0168 0.0168"/>
            <geom name="upper_arm_link" type="capsule" fromto="0.03 0 0 0.27 0 0" size="0.045"/>

            <body name="forearm" pos="0.30 0 0" gravcomp="1">
              <joint name="elbow" class="elbow" axis="0 0 -1" range="-0.2 2.6"/>
              <geom name="elbow_housing" type="sphere" size="0.045"/>
              <!-- 1.2 kg cylinder, r = 0.035 m, L = 0.28 m, centre of mass at 43 %. -->
              <inertial pos="0.12 0 0" mass="1.2" diaginertia="0.0007 0.0082 0.0082"/>
              <geom name="forearm_link" type="capsule" fromto="0.04 0 0 0.25 0 0" size="0.035"/>

              <body name="wrist_roll_link" pos="0.28 0 0" gravcomp="1">
                <joint name="wrist_roll" class="wrist_roll" axis="1 0 0" range="-2.6 2.6"/>
                <inertial pos="0 0 0" mass="0.3" diaginertia="0.0003 0.0003 0.0003"/>
                <geom name="wrist_housing" type="sphere" size="0.035"/>

                <body name="wrist_pitch_link" gravcomp="1">
                  <joint name="wrist_pitch" class="wrist" axis="0 1 0" range="-1.4 1.4"/>
                  <inertial pos="0 0 0" mass="0.2" diaginertia="0.0002 0.0002 0.0002"/>

                  <body name="hand" gravcomp="1">
                    <joint name="wrist_yaw" class="wrist" axis="0 0 -1" range="-1.2 1.6"/>
                    <!-- 0.45 kg hand, ~0.09 x 0.08 x 0.04 m box. -->
                    <inertial pos="0.05 0 0" mass="0.45" diaginertia="0.0003 0.0004 0.0005"/>
                    <geom name="palm" type="box" pos="0.045 0 0" size="0.04 0.02 0.04"/>
                    <!-- The bat is attached here: its model origin is the grip point. -->
                    <site name="grip" pos="0.08 0 0" size="0.01" rgba="1 0.6 0 1"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="shoulder_yaw" joint="shoulder_yaw" class="shoulder"/>
    <position name="shoulder_pitch" joint="shoulder_pitch" class="shoulder"/>
    <position name="shoulder_roll" joint="shoulder_roll" class="shoulder_roll"/>
    <position name="elbow" joint="elbow" class="elbow"/>
    <position name="wrist_roll" joint="wrist_roll" class="wrist_roll"/>
    <position name="wrist_pitch" joint="wrist_pitch" class="wrist"/>
    <position name="wrist_yaw" joint="wrist_yaw" class="wrist"/>
  </actuator>
</mujoco>
