<!--
  The 3R arm of Posiadała and Tomala, "Optimization of work cycle of manipulator with revolute
  joints": the paper's Tab. 2 with the inertia tensors and kinematic convention of
  ../shared/spec.md §1. How the model was derived: assets/README.md.
-->
<mujoco model="workcycle_3r">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81"/>

  <default>
    <default class="arm">
      <joint type="hinge" damping="0" armature="0" frictionloss="0"/>
      <geom type="capsule" contype="0" conaffinity="0" density="0" group="2" rgba="0.55 0.6 0.7 1"/>
    </default>
  </default>

  <worldbody>
    <light name="top" pos="0 0 4" dir="0 0 -1"/>
    <geom name="floor" type="plane" size="3 3 0.05" rgba="0.8 0.8 0.8 1"/>
    <!-- Link 1: vertical column, l1 = 0.4 m, 0.9 kg (Tab. 2); J1 about its centre (spec §1). -->
    <body name="link1" pos="0 0 0">
      <inertial pos="0 0 0.2" mass="0.9" diaginertia="0.05 0.03 0.05"/>
      <joint name="j1" class="arm" axis="0 0 1"/>
      <geom name="link1" class="arm" fromto="0 0 0.02 0 0 0.4" size="0.04"/>
      <!-- Link 2: l2 = 1 m, 1.2 kg; φ2 = 0 points it up; J2 = diag(0.1, 0.1, 0.002). -->
      <body name="link2" pos="0 0 0.4">
        <inertial pos="0 0 0.5" mass="1.2" diaginertia="0.1 0.1 0.002"/>
        <joint name="j2" class="arm" axis="0 1 0"/>
        <geom name="link2" class="arm" fromto="0 0 0 0 0 1" size="0.03"/>
        <!-- Link 3: l3 = 1 m, 1.0 kg; φ3 relative to link 2; J3 = diag(0.1, 0.1, 0.002). -->
        <body name="link3" pos="0 0 1">
          <inertial pos="0 0 0.5" mass="1.0" diaginertia="0.1 0.1 0.002"/>
          <joint name="j3" class="arm" axis="0 1 0"/>
          <geom name="link3" class="arm" fromto="0 0 0 0 0 1" size="0.025"/>
          <!-- Payload: 2 kg point mass at the end effector Ω (Tab. 2). -->
          <body name="payload" pos="0 0 1">
            <inertial pos="0 0 0" mass="2" diaginertia="0 0 0"/>
            <site name="ee" size="0.03" rgba="0.9 0.3 0.2 1"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- Torque limits M_max = (10, 50, 30) N·m: the paper's constraint (10), spec §5. -->
    <motor name="m1" joint="j1" ctrlrange="-10 10"/>
    <motor name="m2" joint="j2" ctrlrange="-50 50"/>
    <motor name="m3" joint="j3" ctrlrange="-30 30"/>
  </actuator>

  <keyframe>
    <!-- Point A of Tab. 1, φ = (−0.266, −0.607, −1.928) rad. -->
    <key name="home" qpos="-0.26625205 -0.60661261 -1.92836743"/>
  </keyframe>
</mujoco>
