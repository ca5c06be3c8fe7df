<!-- Stand-alone view of the spoon (fixed to the world at its object frame). -->
<mujoco model="spoon scene">
  <include file="../common/options.xml"/>
  <include file="spoon.xml"/>
  <worldbody>
    <light pos="0 0 1" dir="0 0 -1" directional="true"/>
  </worldbody>
</mujoco>
