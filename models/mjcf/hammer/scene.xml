<!-- Stand-alone view of the hammer (fixed to the world at its object frame). -->
<mujoco model="hammer scene">
  <include file="../common/options.xml"/>
  <include file="hammer.xml"/>
  <worldbody>
    <light pos="0 0 1" dir="0 0 -1" directional="true"/>
  </worldbody>
</mujoco>
