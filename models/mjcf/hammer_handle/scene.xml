<!-- Stand-alone view of the hammer handle (fixed to the world at its object frame). -->
<mujoco model="hammer_handle scene">
  <include file="../common/options.xml"/>
  <include file="hammer_handle.xml"/>
  <worldbody>
    <light pos="0 0 1" dir="0 0 -1" directional="true"/>
  </worldbody>
</mujoco>
