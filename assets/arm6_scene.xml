<!-- The cell of arm6.xml: the robot on a floor, under a light (the robot file stays free of the scene). -->
<mujoco model="arm6 scene">
  <include file="arm6.xml"/>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05"/>
  </worldbody>
</mujoco>
