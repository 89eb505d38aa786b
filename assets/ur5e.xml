<!--
  A Universal Robots UR5e, torque-controlled: the robot alone (assets/ur5e_scene.xml adds the
  floor and the light). Every number is from shared/robots/ur5e.md, which restates Universal
  Robots' published joint torque and speed limits and the inertials and kinematics of the
  BSD-3-Clause UR5e description in google-deepmind/mujoco_menagerie
  (universal_robots_ur5e/ur5e.xml, derived from the ros-industrial URDF). The derivation, and what
  was left out: assets/ur5e.md.

  Kinematic convention (MuJoCo's): each body's pos/quat is relative to its parent, each joint sits
  at its body's origin and turns about the axis given in its body's frame. q = 0 is the arm
  stretched out horizontally. All angles are in radians, lengths in metres, masses in kilograms.

  Names: the bodies and joints keep their published (URDF) names, shoulder_pan_joint ..
  wrist_3_joint; the motor of each joint is the joint's name without "_joint" (shoulder_pan ..
  wrist_3), the rows of the limits table. The end effector is the site ee at the tool flange.
-->
<mujoco model="ur5e">
  <compiler angle="radian" autolimits="true"/>

  <!-- RK4 at 1 ms, as assets/arm.xml (sim/replay.py says why). Gravity 9.81 m/s² along -z. -->
  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81"/>

  <default>
    <default class="ur5e">
      <!-- Armature 0.1 kg·m² on every joint, no damping or friction: the current menagerie file's
           (shared/robots/ur5e.md). The armature is most of a wrist joint's inertia, so the analytic
           model carries it (assets/ur5e.md). Range ±2π rad, the published range of every joint
           but the elbow. -->
      <joint type="hinge" damping="0" armature="0.1" frictionloss="0"
             range="-6.283185307179586 6.283185307179586"/>
      <!-- Geoms carry no mass: every body has an explicit <inertial>. -->
      <geom type="capsule" density="0"/>
      <!-- Torque drives: gear 1, so torque equals control. forcerange is the drive's saturation
           (MuJoCo clamps the applied torque to it whatever the command) and ctrlrange bounds the
           command the same way. Limits: Universal Robots' published maximum joint torques,
           https://www.universal-robots.com/articles/ur/robot-care-maintenance/max-joint-torques/
           (UR5e: base, shoulder and elbow are size-3 joints, the three wrists size-1). -->
      <motor gear="1"/>
      <default class="size3">
        <motor ctrlrange="-150 150" forcerange="-150 150"/>  <!-- 150 N·m, published -->
      </default>
      <default class="size1">
        <motor ctrlrange="-28 28" forcerange="-28 28"/>  <!-- 28 N·m, published -->
      </default>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" material="ur5e_link"/>
      </default>
      <default class="collision">
        <!-- Used only to detect contacts with the floor and between non-adjacent links. -->
        <geom group="3" rgba="0.8 0.3 0.3 0.3"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="ur5e_base" rgba="0.1 0.1 0.1 1"/>
    <material name="ur5e_link" rgba="0.82 0.82 0.82 1"/>
    <material name="ur5e_joint" rgba="0.49 0.68 0.8 1"/>
  </asset>

  <!-- Geoms are primitive envelopes of the links, sized by eye (no mass, no data behind them):
       cylinders for the joint housings (radius 6 cm at the shoulder, 5.5 cm at the elbow, 4 cm
       at the wrists), capsules for the two tubes. Their only roles are drawing and contact
       detection. -->
  <worldbody>
    <!-- base: fixed to the world, turned 180° about z (quat 0 0 0 -1, the menagerie's since its
         2024-12-19 change); m = 4.0 kg, COM at the origin. -->
    <body name="base" quat="0 0 0 -1" childclass="ur5e">
      <inertial pos="0 0 0" mass="4.0" diaginertia="0.00443333156 0.00443333156 0.0072"/>
      <geom name="base_visual" class="visual" type="cylinder" pos="0 0 0.0375" size="0.075 0.0375"
            material="ur5e_base"/>
      <geom name="base_collision" class="collision" type="cylinder" pos="0 0 0.0375"
            size="0.075 0.0375"/>

      <!-- shoulder_link: 0.163 m above the base; shoulder_pan_joint about z; m = 3.7 kg. -->
      <body name="shoulder_link" pos="0 0 0.163">
        <inertial pos="0 0 0" mass="3.7" diaginertia="0.0102675 0.0102675 0.00666"/>
        <joint name="shoulder_pan_joint" axis="0 0 1"/>
        <geom name="shoulder_visual" class="visual" type="cylinder" pos="0 0 -0.02" size="0.06 0.06"
              material="ur5e_joint"/>
        <geom name="shoulder_collision" class="collision" type="cylinder" pos="0 0 -0.02"
              size="0.06 0.06"/>

        <!-- upper_arm_link: 0.138 m along y, turned 90° about y (quat 1 0 1 0);
             shoulder_lift_joint about y; m = 8.393 kg, COM 0.2125 m along the tube. -->
        <body name="upper_arm_link" pos="0 0.138 0" quat="1 0 1 0">
          <inertial pos="0 0 0.2125" mass="8.393" diaginertia="0.133886 0.133886 0.0151074"/>
          <joint name="shoulder_lift_joint" axis="0 1 0"/>
          <geom name="upper_arm_housing_visual" class="visual" type="cylinder" pos="0 -0.04 0"
                quat="1 1 0 0" size="0.06 0.06" material="ur5e_joint"/>
          <geom name="upper_arm_housing_collision" class="collision" type="cylinder" pos="0 -0.04 0"
                quat="1 1 0 0" size="0.06 0.06"/>
          <geom name="upper_arm_tube_visual" class="visual" fromto="0 0 0.07 0 0 0.36" size="0.05"/>
          <geom name="upper_arm_tube_collision" class="collision" fromto="0 0 0.07 0 0 0.36"
                size="0.05"/>

          <!-- forearm_link: 0.425 m along the upper arm, 0.131 m back along -y;
               elbow_joint about y, range ±π; m = 2.275 kg, COM 0.196 m along the tube. -->
          <body name="forearm_link" pos="0 -0.131 0.425">
            <inertial pos="0 0 0.196" mass="2.275" diaginertia="0.0311796 0.0311796 0.004095"/>
            <joint name="elbow_joint" axis="0 1 0" range="-3.141592653589793 3.141592653589793"/>
            <geom name="forearm_housing_visual" class="visual" type="cylinder" pos="0 0.08 0"
                  quat="1 1 0 0" size="0.055 0.06" material="ur5e_joint"/>
            <geom name="forearm_housing_collision" class="collision" type="cylinder" pos="0 0.08 0"
                  quat="1 1 0 0" size="0.055 0.06"/>
            <geom name="forearm_tube_visual" class="visual" fromto="0 0 0.06 0 0 0.35" size="0.038"/>
            <geom name="forearm_tube_collision" class="collision" fromto="0 0 0.06 0 0 0.35"
                  size="0.038"/>

            <!-- wrist_1_link: 0.392 m along the forearm, turned 90° about y (quat 1 0 1 0);
                 wrist_1_joint about y; m = 1.219 kg, COM at the wrist_2 joint (0.127 m along y). -->
            <body name="wrist_1_link" pos="0 0 0.392" quat="1 0 1 0">
              <inertial pos="0 0.127 0" mass="1.219" diaginertia="0.0025599 0.0025599 0.0021942"/>
              <joint name="wrist_1_joint" axis="0 1 0"/>
              <geom name="wrist_1_visual" class="visual" type="cylinder" pos="0 0.05 0" quat="1 1 0 0"
                    size="0.04 0.07" material="ur5e_joint"/>
              <geom name="wrist_1_collision" class="collision" type="cylinder" pos="0 0.05 0"
                    quat="1 1 0 0" size="0.04 0.07"/>

              <!-- wrist_2_link: 0.127 m along y; wrist_2_joint about z; m = 1.219 kg,
                   COM at the wrist_3 joint (0.1 m along z). -->
              <body name="wrist_2_link" pos="0 0.127 0">
                <inertial pos="0 0 0.1" mass="1.219" diaginertia="0.0025599 0.0025599 0.0021942"/>
                <joint name="wrist_2_joint" axis="0 0 1"/>
                <geom name="wrist_2_visual" class="visual" type="cylinder" pos="0 0 0.04"
                      size="0.04 0.06" material="ur5e_joint"/>
                <geom name="wrist_2_collision" class="collision" type="cylinder" pos="0 0 0.04"
                      size="0.04 0.06"/>

                <!-- wrist_3_link: 0.1 m along z; wrist_3_joint about y; m = 0.1889 kg, COM
                     0.0771683 m along y, principal axes turned 90° about z (iquat 1 0 0 1). -->
                <body name="wrist_3_link" pos="0 0 0.1">
                  <inertial pos="0 0.0771683 0" quat="1 0 0 1" mass="0.1889"
                            diaginertia="0.000132134 9.90863e-05 9.90863e-05"/>
                  <joint name="wrist_3_joint" axis="0 1 0"/>
                  <geom name="wrist_3_visual" class="visual" type="cylinder" pos="0 0.08 0"
                        quat="1 1 0 0" size="0.04 0.02" material="ur5e_base"/>
                  <geom name="wrist_3_collision" class="collision" type="cylinder" pos="0 0.08 0"
                        quat="1 1 0 0" size="0.04 0.02"/>
                  <!-- The tool flange, 0.1 m along y: the end effector. Unrotated, so its frame is
                       wrist_3_link's (y out of the flange). -->
                  <site name="ee" pos="0 0.1 0" size="0.01" rgba="0.9 0.2 0.2 1"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- One torque motor per joint, named after it; limits from the classes above. -->
    <motor name="shoulder_pan" joint="shoulder_pan_joint" class="size3"/>    <!-- 150 N·m -->
    <motor name="shoulder_lift" joint="shoulder_lift_joint" class="size3"/>  <!-- 150 N·m -->
    <motor name="elbow" joint="elbow_joint" class="size3"/>                  <!-- 150 N·m -->
    <motor name="wrist_1" joint="wrist_1_joint" class="size1"/>              <!-- 28 N·m -->
    <motor name="wrist_2" joint="wrist_2_joint" class="size1"/>              <!-- 28 N·m -->
    <motor name="wrist_3" joint="wrist_3_joint" class="size1"/>              <!-- 28 N·m -->
  </actuator>

  <keyframe>
    <!-- The published home pose q = (−π/2, −π/2, π/2, −π/2, −π/2, 0) rad, at rest. -->
    <key name="home" qpos="-1.5707963267948966 -1.5707963267948966 1.5707963267948966
                           -1.5707963267948966 -1.5707963267948966 0"/>
  </keyframe>
</mujoco>
