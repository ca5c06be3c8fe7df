<!-- Stand-alone view of the hand (fixed to the world at its hand frame). -->
<mujoco model="hand scene">
  <include file="../common/options.xml"/>
  <include file="hand.xml"/>
  <worldbody>
    <light pos="0 0 1" dir="0 0 -1" directional="true"/>
  </worldbody>
</mujoco>
