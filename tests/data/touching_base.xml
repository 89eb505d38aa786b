<!-- A 2-joint test arm whose fixed base touches its first moving link (tests/test_task.py), as a
     real arm's base may touch its shoulder: the base's cylinder reaches 2 cm into the shoulder's
     capsule at every configuration. MuJoCo tests the pair (the base is part of the world, and
     only bodies that both move are spared their parent's contacts). -->
<mujoco model="touching_base">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="RK4"/>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 0.05"/>
    <body name="base" pos="0 0 0.1">
      <geom type="cylinder" size="0.08 0.1" density="1000"/>
      <body name="shoulder" pos="0 0 0.17">
        <joint name="yaw" axis="0 0 1" range="-2.5 2.5"/>
        <geom type="capsule" fromto="0 0 -0.05 0 0 0.2" size="0.04" density="1000"/>
        <body name="arm" pos="0 0 0.2">
          <joint name="pitch" axis="0 1 0" range="-1.5 1.5"/>
          <geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.03" density="1000"/>
          <site name="tool" pos="0.45 0 0"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="m_yaw" joint="yaw" ctrlrange="-60 60"/>
    <motor name="m_pitch" joint="pitch" ctrlrange="-60 60"/>
  </actuator>
</mujoco>
