<!-- Stand-alone view of the plate (fixed to the world at its object frame). -->
<mujoco model="plate scene">
  <include file="../common/options.xml"/>
  <include file="plate.xml"/>
  <worldbody>
    <light pos="0 0 1" dir="0 0 -1" directional="true"/>
  </worldbody>
</mujoco>
