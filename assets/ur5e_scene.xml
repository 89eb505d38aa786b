<!--
  The UR5e's cell: the robot of assets/ur5e.xml on a floor, under a light. The robot file stays
  free of the scene, so the same arm can be placed in another cell; this file is the one to
  load (assets/ur5e.md).
-->
<mujoco model="ur5e_scene">
  <include file="ur5e.xml"/>

  <statistic center="0 0.3 0.4" extent="1"/>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.25 0.3 0.35" rgb2="0.35 0.4 0.45"
             width="300" height="300" mark="edge" markrgb="0.6 0.6 0.6"/>
    <material name="floor" texture="grid" texrepeat="8 8" reflectance="0.1"/>
  </asset>

  <worldbody>
    <light name="top" pos="0 0 3" dir="0 0 -1" directional="true"/>
    <camera name="overview" pos="1.6 -1.6 1.2" xyaxes="1 1 0 -0.35 0.35 0.87"/>
    <!-- The floor at z = 0, the base's underside. Base and floor are both fixed to the world,
         so MuJoCo never tests them against each other; every moving link is tested. -->
    <geom name="floor" type="plane" size="0 0 0.05" material="floor"/>
  </worldbody>
</mujoco>
