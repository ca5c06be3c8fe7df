<!-- Stand-alone view of the spray bottle (fixed to the world at its object frame). -->
<mujoco model="spray_bottle scene">
  <include file="../common/options.xml"/>
  <include file="spray_bottle.xml"/>
  <worldbody>
    <light pos="0 0 1" dir="0 0 -1" directional="true"/>
  </worldbody>
</mujoco>
