<!-- A 6-joint test arm in the form MuJoCo Menagerie's arms take (tests/test_menagerie_style.py; assets/arm6.toml runs it),
     written for this project from these facts, not copied from any robot file:
     - every body has an explicit <inertial>; collision and visual geoms live in <default> classes;
     - the drives are servos: position servos (<general> with an affine bias, and <position>),
       one velocity servo, each with a forcerange (the drive's torque limit);
     - every joint has armature (rotor inertia), damping and frictionloss, from its class;
     - a two-finger gripper: two slide joints coupled by an equality, one position servo;
     - no site anywhere: the end effector is a body (the flange) with an offset;
     - a "home" keyframe.
     The robot stays apart from the scene (arm6_scene.xml includes it, with the floor). -->
<mujoco model="arm6">
  <compiler angle="radian" autolimits="true"/>
  <option integrator="implicitfast"/>

  <default>
    <default class="arm6">
      <joint axis="0 1 0" range="-3.1 3.1" armature="0.1" damping="1.0" frictionloss="0.5"/>
      <general dyntype="none" biastype="affine" ctrlrange="-3.1 3.1"/>
      <default class="large">
        <general gainprm="2000" biasprm="0 -2000 -200" forcerange="-150 150"/>
      </default>
      <default class="small">
        <joint armature="0.02" damping="0.2" frictionloss="0.1"/>
        <general gainprm="500" biasprm="0 -500 -50" forcerange="-28 28"/>
      </default>
      <default class="visual">
        <geom type="capsule" contype="0" conaffinity="0" group="2" density="0"/>
      </default>
      <default class="collision">
        <geom type="capsule" group="3"/>
      </default>
      <default class="finger">
        <joint type="slide" axis="0 1 0" range="0 0.04" armature="0" damping="2" frictionloss="0"/>
        <geom type="box" size="0.008 0.004 0.02" group="3"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base" childclass="arm6">
      <inertial pos="0 0 0.05" mass="4" diaginertia="0.01 0.01 0.008"/>
      <geom class="collision" type="cylinder" size="0.07 0.05" pos="0 0 0.05"/>
      <body name="turret" pos="0 0 0.12">
        <inertial pos="0 0 0.06" mass="3.5" diaginertia="0.012 0.012 0.008"/>
        <joint name="yaw" axis="0 0 1" range="-6.2 6.2"/>
        <geom class="collision" size="0.05" fromto="0 0 0.02 0 0 0.12"/>
        <body name="upper_arm" pos="0 0.09 0.14">
          <inertial pos="0 0 0.2" mass="3" diaginertia="0.045 0.045 0.004"/>
          <joint name="shoulder"/>
          <geom class="collision" size="0.045" fromto="0 0 0.06 0 0 0.36"/>
          <body name="forearm" pos="0 -0.07 0.42">
            <inertial pos="0 0 0.17" mass="1.8" diaginertia="0.02 0.02 0.002"/>
            <joint name="elbow" range="-2.8 2.8"/>
            <geom class="collision" size="0.035" fromto="0 0 0.06 0 0 0.32"/>
            <body name="wrist_1" pos="0 0 0.38">
              <inertial pos="0 0 0.03" mass="0.8" diaginertia="0.0012 0.0012 0.0008"/>
              <joint name="wrist_roll" class="small" axis="0 0 1"/>
              <geom class="collision" size="0.03" fromto="0 0 0 0 0 0.06"/>
              <body name="wrist_2" pos="0 0 0.08">
                <inertial pos="0 0.02 0.02" mass="0.6" diaginertia="0.0008 0.0007 0.0006"/>
                <joint name="wrist_pitch" class="small"/>
                <geom class="collision" size="0.028" fromto="0 -0.03 0.02 0 0.03 0.02"/>
                <body name="flange" pos="0 0 0.06" quat="0.7071068 0 0 0.7071068">
                  <inertial pos="0 0 0.01" mass="0.3" diaginertia="0.0003 0.0003 0.0004"/>
                  <joint name="flange_roll" class="small" axis="0 0 1"/>
                  <geom class="visual" type="cylinder" size="0.03 0.01" pos="0 0 0.01"/>
                  <body name="hand" pos="0 0 0.02">
                    <inertial pos="0 0 0.03" mass="0.5" diaginertia="0.0006 0.0004 0.0005"/>
                    <geom class="collision" type="box" size="0.04 0.015 0.02" pos="0 0 0.02"/>
                    <body name="left_finger" pos="0 0.01 0.06">
                      <inertial pos="0 0 0.02" mass="0.04" diaginertia="1e-5 1e-5 5e-6"/>
                      <joint name="left_finger" class="finger"/>
                      <geom class="finger" pos="0 0.004 0.02"/>
                    </body>
                    <body name="right_finger" pos="0 -0.01 0.06">
                      <inertial pos="0 0 0.02" mass="0.04" diaginertia="1e-5 1e-5 5e-6"/>
                      <joint name="right_finger" class="finger" axis="0 -1 0"/>
                      <geom class="finger" pos="0 -0.004 0.02"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <exclude body1="base" body2="turret"/>
  </contact>

  <equality>
    <joint name="fingers" joint1="right_finger" joint2="left_finger" polycoef="0 1 0 0 0"/>
  </equality>

  <actuator>
    <general name="yaw" class="large" joint="yaw" ctrlrange="-6.2 6.2"/>
    <general name="shoulder" class="large" joint="shoulder"/>
    <general name="elbow" class="large" joint="elbow" ctrlrange="-2.8 2.8" forcerange="-100 100"/>
    <position name="wrist_roll" class="small" joint="wrist_roll" kp="500" kv="50"/>
    <velocity name="wrist_pitch" class="small" joint="wrist_pitch" kv="40" ctrlrange="-3 3"/>
    <general name="flange_roll" class="small" joint="flange_roll" forcerange="-12 12"/>
    <position name="gripper" joint="left_finger" kp="200" ctrlrange="0 0.04" forcerange="-20 20"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0 -0.4 1.2 0 0.8 0 0.02 0.02" ctrl="0 -0.4 1.2 0 0 0 0.02"/>
  </keyframe>
</mujoco>
