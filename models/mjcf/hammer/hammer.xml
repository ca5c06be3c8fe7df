<!--
  graspaff hammer: wooden handle + steel head, primitives only.
  All numbers come from sim/objects.py HAMMER (tests/sim/test_sim_hand.py checks the compiled
  model against it).

  Object frame: origin on the handle axis at the butt end of the handle; +z along the handle
  toward the head; +x along the head toward the striking face; +y = z cross x.

  handle  capsule, radius 0.015, spanning z in [0, 0.30] (caps included), 0.15 kg (wood)
  head    box 0.10 (x) x 0.024 (y) x 0.024 (z), centred on the axis, z in [0.30, 0.324], 0.45 kg
          (steel)
  total   0.60 kg; centre of mass on the axis at z = 0.2715

  One rigid body named "hammer" at the model origin, no joint: sim/scene.py attaches it and adds
  the free joint. Collision geoms use the shared class "collision", render geoms "visual".
-->
<mujoco model="hammer">
  <include file="../common/defaults.xml"/>

  <worldbody>
    <body name="hammer">
      <geom name="handle" class="collision" type="capsule" fromto="0 0 0.015 0 0 0.285"
            size="0.015" mass="0.15"/>
      <geom name="head" class="collision" type="box" pos="0 0 0.312" size="0.05 0.012 0.012"
            mass="0.45"/>
      <geom name="handle_visual" class="visual" type="capsule" fromto="0 0 0.015 0 0 0.285"
            size="0.015" rgba="0.72 0.52 0.3 1"/>
      <geom name="head_visual" class="visual" type="box" pos="0 0 0.312" size="0.05 0.012 0.012"
            rgba="0.55 0.57 0.6 1"/>
    </body>
  </worldbody>
</mujoco>
