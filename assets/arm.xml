<!--
  The 3R arm of B. Posiadała and M. Tomala, "Optimization of work cycle of manipulator with
  revolute joints": Tab. 2 of the paper with the inertia tensors and the kinematic convention of
  shared/spec.md §1. How the model was derived, and what code relies on it: assets/README.md.

  Kinematic convention (spec §1): j1 turns about the vertical z axis; j2 and j3 turn about the
  y axis of their link frames. Every link frame has its z axis along the link and its y axis
  along the joint axis, so phi2 = 0 points link 2 straight up and phi3 is link 3's angle
  relative to link 2. All angles are in radians, lengths in metres, masses in kilograms.

  sim/mjcf.py reads the analytic parameters back from the compiled model by name, and rejects a
  model that is not a chain of this shape. Scenario-specific values (payload, lengths, limits,
  damping, ...) are applied in code with mujoco.MjSpec (sim.model.build_model), never by editing
  a copy of this file.
-->
<mujoco model="workcycle_3r">
  <compiler angle="radian" autolimits="true"/>

  <!-- RK4 at 1 ms; sim/replay.py says why. Gravity g = 9.81 m/s² along -z (spec §1). -->
  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81"/>

  <default>
    <default class="arm">
      <!-- Zero damping, armature and friction: the analytic model (spec §2) has none. -->
      <joint type="hinge" damping="0" armature="0" frictionloss="0"/>
      <!-- Geoms carry no mass: every body has an explicit <inertial>. -->
      <geom type="capsule" density="0"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" material="link"/>
      </default>
      <default class="collision">
        <!-- Used only to detect contacts with the floor and between non-adjacent links. -->
        <geom group="3" rgba="0.8 0.3 0.3 0.3"/>
      </default>
    </default>
  </default>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.25 0.3 0.35" rgb2="0.35 0.4 0.45"
             width="300" height="300" mark="edge" markrgb="0.6 0.6 0.6"/>
    <material name="floor" texture="grid" texrepeat="8 8" reflectance="0.1"/>
    <material name="link" rgba="0.55 0.6 0.7 1"/>
    <material name="base" rgba="0.3 0.3 0.35 1"/>
    <material name="payload" rgba="0.9 0.45 0.15 1"/>
  </asset>

  <worldbody>
    <light name="top" pos="0 0 4" dir="0 0 -1" directional="true"/>
    <camera name="overview" pos="3.2 -3.2 2.4" xyaxes="1 1 0 -0.35 0.35 0.87"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="floor"/>
    <geom name="base_plate" type="cylinder" pos="0 0 0.005" size="0.12 0.005" material="base"
          contype="0" conaffinity="0" group="2"/>

    <!-- Link 1: the vertical column, l1 = 0.4 m, m1 = 0.9 kg (Tab. 2), centre of mass at
         mid-link (spec §1); J1 = diag(0.05, 0.03, 0.05) kg·m² about it (spec §1). -->
    <body name="link1" childclass="arm">
      <inertial pos="0 0 0.2" mass="0.9" diaginertia="0.05 0.03 0.05"/>
      <joint name="j1" axis="0 0 1"/>
      <geom name="link1_visual" class="visual" fromto="0 0 0.05 0 0 0.4" size="0.04"/>
      <geom name="link1_collision" class="collision" fromto="0 0 0.05 0 0 0.4" size="0.04"/>

      <!-- Link 2: l2 = 1 m, m2 = 1.2 kg (Tab. 2), hinged at the top of link 1;
           J2 = diag(0.1, 0.1, 0.002) kg·m² (spec §1). -->
      <body name="link2" pos="0 0 0.4">
        <inertial pos="0 0 0.5" mass="1.2" diaginertia="0.1 0.1 0.002"/>
        <joint name="j2" axis="0 1 0"/>
        <geom name="link2_visual" class="visual" fromto="0 0 0 0 0 1" size="0.03"/>
        <geom name="link2_collision" class="collision" fromto="0 0 0 0 0 1" size="0.03"/>

        <!-- Link 3: l3 = 1 m, m3 = 1.0 kg (Tab. 2), hinged at the tip of link 2;
             J3 = diag(0.1, 0.1, 0.002) kg·m² (spec §1). -->
        <body name="link3" pos="0 0 1">
          <inertial pos="0 0 0.5" mass="1.0" diaginertia="0.1 0.1 0.002"/>
          <joint name="j3" axis="0 1 0"/>
          <geom name="link3_visual" class="visual" fromto="0 0 0 0 0 1" size="0.025"/>
          <geom name="link3_collision" class="collision" fromto="0 0 0 0 0 1" size="0.025"/>

          <!-- Payload: a 2 kg point mass at the end effector, the tip of link 3 (Tab. 2). -->
          <body name="payload" pos="0 0 1">
            <inertial pos="0 0 0" mass="2" diaginertia="0 0 0"/>
            <site name="ee" size="0.01" rgba="0.9 0.2 0.2 1"/>
            <geom name="payload_visual" class="visual" type="sphere" size="0.04" material="payload"/>
            <geom name="payload_collision" class="collision" type="sphere" size="0.04"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- Torque limits M_max = (10, 50, 30) N·m: constraint (10) of the paper, spec §5.
         forcerange is the drive's saturation: MuJoCo clamps the applied torque to it whatever
         the command. ctrlrange bounds the command the same way, so a motor (gear 1) never
         applies more than its limit. -->
    <motor name="m1" joint="j1" gear="1" ctrlrange="-10 10" forcerange="-10 10"/>  <!-- M_max,1 = 10 N·m, spec §5 -->
    <motor name="m2" joint="j2" gear="1" ctrlrange="-50 50" forcerange="-50 50"/>  <!-- M_max,2 = 50 N·m, spec §5 -->
    <motor name="m3" joint="j3" gear="1" ctrlrange="-30 30" forcerange="-30 30"/>  <!-- M_max,3 = 30 N·m, spec §5 -->
  </actuator>

  <keyframe>
    <!-- Point A of Tab. 1 as published, phi = (-0.266, -0.607, -1.928) rad: the start of the
         paper's cycle, at rest. -->
    <key name="home" qpos="-0.266 -0.607 -1.928"/>
  </keyframe>
</mujoco>
