<!--
  Spray bottle (graspaff object model). All numbers derive from sim/objects.py (SPRAY_BOTTLE);
  see README.md.

  Frame: origin at the centre of the base; +z up the bottle's axis; +x toward the front
  (trigger side); +y = z cross x (the bottle's left seen from the front).
  Body: cylinder r 0.045 m, z in [0, 0.17]. Shoulder: cone r 0.045 -> 0.016 m, z in
  [0.17, 0.19]. Neck: cylinder r 0.016 m, z in [0.19, 0.26]. Head: box x in [-0.025, 0.05],
  y in [-0.016, 0.016], z in [0.26, 0.3]. Trigger: a separate bar 0.012 (x) x 0.014 (y) x
  0.035 (z) m hanging below the head's front, x in [0.038, 0.05], z in [0.225, 0.26]: the open
  gap between the neck (x = 0.016) and the trigger is 2.2 cm, so a finger fits in it.
  Mass 0.50 kg.

  Collision: primitives (cylinders, boxes) and one convex frustum mesh for the shoulder, each
  convex, so the neck can be wrapped and the trigger is a separate piece in front of it.
  Visual: a smooth revolved mesh (body with a rounded base edge, shoulder, neck) plus the head
  and trigger boxes.
  Mass properties: the <inertial> below is trimesh's exact result for the visual solids at
  uniform density (a sealed bottle, liquid treated as spread through it) scaled to 0.50 kg
  (printed by the inertial option of scripts/make_meshes.py; a test checks it).
-->
<mujoco model="spray_bottle">
  <include file="../common/defaults.xml"/>

  <asset>
    <mesh name="spray_bottle_visual" file="assets/spray_bottle_visual.stl"/>
    <mesh name="spray_bottle_shoulder" file="assets/spray_bottle_shoulder.stl"/>
  </asset>

  <worldbody>
    <body name="spray_bottle">
      <inertial pos="0.00112400421 0 0.110910308" mass="0.5" fullinertia="0.00298532894 0.00300903334 0.000466638076 0 -9.12908665e-05 0"/>
      <geom name="body" class="collision" type="cylinder" size="0.045 0.085" pos="0 0 0.085"/>
      <geom name="shoulder" class="collision" type="mesh" mesh="spray_bottle_shoulder"/>
      <geom name="neck" class="collision" type="cylinder" size="0.016 0.035" pos="0 0 0.225"/>
      <geom name="head" class="collision" type="box" size="0.0375 0.016 0.02" pos="0.0125 0 0.28"/>
      <geom name="trigger" class="collision" type="box" size="0.006 0.007 0.0175" pos="0.044 0 0.2425"/>
      <geom name="bottle_visual" class="visual" type="mesh" mesh="spray_bottle_visual" rgba="0.35 0.6 0.85 1"/>
      <geom name="head_visual" class="visual" type="box" size="0.0375 0.016 0.02" pos="0.0125 0 0.28" rgba="0.95 0.95 0.95 1"/>
      <geom name="trigger_visual" class="visual" type="box" size="0.006 0.007 0.0175" pos="0.044 0 0.2425" rgba="0.95 0.95 0.95 1"/>
    </body>
  </worldbody>
</mujoco>
