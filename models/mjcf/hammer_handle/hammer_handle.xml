<!--
  graspaff hammer handle: the turned-wood handle of the hammer alone, as the original study
  demonstrated its grasps on (docs/spec.md §5). All numbers come from sim/objects.py HAMMER_HANDLE
  (tests/sim/test_sim_hand.py checks the compiled model against it); see README.md.

  Object frame: origin on the handle axis at its butt end; +z along the handle toward the end
  where a head would sit; x, y across it (the handle is round: any pair).

  handle  capsule, radius 0.015, spanning z in [0, 0.30] (caps included), 0.15 kg (hickory)
          centre of mass on the axis at z = 0.15

  One rigid body named "hammer_handle" at the model origin, no joint: sim/scene.py attaches it
  and adds the free joint. Collision geoms use the shared class "collision", render geoms
  "visual".
-->
<mujoco model="hammer_handle">
  <include file="../common/defaults.xml"/>

  <worldbody>
    <body name="hammer_handle">
      <geom name="handle" class="collision" type="capsule" fromto="0 0 0.015 0 0 0.285"
            size="0.015" mass="0.15"/>
      <geom name="handle_visual" class="visual" type="capsule" fromto="0 0 0.015 0 0 0.285"
            size="0.015" rgba="0.72 0.52 0.3 1"/>
    </body>
  </worldbody>
</mujoco>
