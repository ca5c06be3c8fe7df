<!--
  Spoon (graspaff object model). All numbers derive from sim/objects.py (SPOON); see README.md.

  Frame: origin at the handle's end, on its centre line; +z along the handle toward the bowl;
  +x out of the bowl's concave (upper) face; +y = z cross x across the handle's width.
  Handle: a bar 0.004 (x) x 0.012 (y) x 0.13 (z) m, z in [0, 0.13]. Bowl: an elliptic
  paraboloid shell 0.06 m long (z in [0.13, 0.19]), 0.04 m wide, 0.01 m deep and 0.002 m
  thick, its rim at x = 0, its hollow toward +x. Mass 0.0105 kg (a plastic spoon; README.md).

  Collision: the handle is a box; the bowl, a non-convex shell, is a central convex cap plus a
  two rings of 12 thin convex shell patches each (meshes from scripts/make_meshes.py in the object
  frame), so its hollow stays hollow. Visual: the box and a smooth closed shell mesh.
  Mass properties: the <inertial> below is trimesh's exact result for the visual solids at
  uniform density scaled to 0.0105 kg (printed by the inertial option of scripts/make_meshes.py; a test checks it).
-->
<mujoco model="spoon">
  <include file="../common/defaults.xml"/>

  <asset>
    <mesh name="spoon_bowl_visual" file="assets/spoon_bowl_visual.stl"/>
    <mesh name="spoon_bowl_cap" file="assets/spoon_bowl_cap.stl"/>
    <mesh name="spoon_bowl_0_00" file="assets/spoon_bowl_0_00.stl"/>
    <mesh name="spoon_bowl_0_01" file="assets/spoon_bowl_0_01.stl"/>
    <mesh name="spoon_bowl_0_02" file="assets/spoon_bowl_0_02.stl"/>
    <mesh name="spoon_bowl_0_03" file="assets/spoon_bowl_0_03.stl"/>
    <mesh name="spoon_bowl_0_04" file="assets/spoon_bowl_0_04.stl"/>
    <mesh name="spoon_bowl_0_05" file="assets/spoon_bowl_0_05.stl"/>
    <mesh name="spoon_bowl_0_06" file="assets/spoon_bowl_0_06.stl"/>
    <mesh name="spoon_bowl_0_07" file="assets/spoon_bowl_0_07.stl"/>
    <mesh name="spoon_bowl_0_08" file="assets/spoon_bowl_0_08.stl"/>
    <mesh name="spoon_bowl_0_09" file="assets/spoon_bowl_0_09.stl"/>
    <mesh name="spoon_bowl_0_10" file="assets/spoon_bowl_0_10.stl"/>
    <mesh name="spoon_bowl_0_11" file="assets/spoon_bowl_0_11.stl"/>
    <mesh name="spoon_bowl_1_00" file="assets/spoon_bowl_1_00.stl"/>
    <mesh name="spoon_bowl_1_01" file="assets/spoon_bowl_1_01.stl"/>
    <mesh name="spoon_bowl_1_02" file="assets/spoon_bowl_1_02.stl"/>
    <mesh name="spoon_bowl_1_03" file="assets/spoon_bowl_1_03.stl"/>
    <mesh name="spoon_bowl_1_04" file="assets/spoon_bowl_1_04.stl"/>
    <mesh name="spoon_bowl_1_05" file="assets/spoon_bowl_1_05.stl"/>
    <mesh name="spoon_bowl_1_06" file="assets/spoon_bowl_1_06.stl"/>
    <mesh name="spoon_bowl_1_07" file="assets/spoon_bowl_1_07.stl"/>
    <mesh name="spoon_bowl_1_08" file="assets/spoon_bowl_1_08.stl"/>
    <mesh name="spoon_bowl_1_09" file="assets/spoon_bowl_1_09.stl"/>
    <mesh name="spoon_bowl_1_10" file="assets/spoon_bowl_1_10.stl"/>
    <mesh name="spoon_bowl_1_11" file="assets/spoon_bowl_1_11.stl"/>
  </asset>

  <worldbody>
    <body name="spoon">
      <inertial pos="-0.00225499447 0 0.100742863" mass="0.0105" fullinertia="3.28235024e-05 3.24819785e-05 6.04500637e-07 0 1.40305743e-06 0"/>
      <geom name="handle" class="collision" type="box" size="0.002 0.006 0.065" pos="0 0 0.065"/>
      <geom name="bowl_cap" class="collision" type="mesh" mesh="spoon_bowl_cap"/>
      <geom name="bowl_0_00" class="collision" type="mesh" mesh="spoon_bowl_0_00"/>
      <geom name="bowl_0_01" class="collision" type="mesh" mesh="spoon_bowl_0_01"/>
      <geom name="bowl_0_02" class="collision" type="mesh" mesh="spoon_bowl_0_02"/>
      <geom name="bowl_0_03" class="collision" type="mesh" mesh="spoon_bowl_0_03"/>
      <geom name="bowl_0_04" class="collision" type="mesh" mesh="spoon_bowl_0_04"/>
      <geom name="bowl_0_05" class="collision" type="mesh" mesh="spoon_bowl_0_05"/>
      <geom name="bowl_0_06" class="collision" type="mesh" mesh="spoon_bowl_0_06"/>
      <geom name="bowl_0_07" class="collision" type="mesh" mesh="spoon_bowl_0_07"/>
      <geom name="bowl_0_08" class="collision" type="mesh" mesh="spoon_bowl_0_08"/>
      <geom name="bowl_0_09" class="collision" type="mesh" mesh="spoon_bowl_0_09"/>
      <geom name="bowl_0_10" class="collision" type="mesh" mesh="spoon_bowl_0_10"/>
      <geom name="bowl_0_11" class="collision" type="mesh" mesh="spoon_bowl_0_11"/>
      <geom name="bowl_1_00" class="collision" type="mesh" mesh="spoon_bowl_1_00"/>
      <geom name="bowl_1_01" class="collision" type="mesh" mesh="spoon_bowl_1_01"/>
      <geom name="bowl_1_02" class="collision" type="mesh" mesh="spoon_bowl_1_02"/>
      <geom name="bowl_1_03" class="collision" type="mesh" mesh="spoon_bowl_1_03"/>
      <geom name="bowl_1_04" class="collision" type="mesh" mesh="spoon_bowl_1_04"/>
      <geom name="bowl_1_05" class="collision" type="mesh" mesh="spoon_bowl_1_05"/>
      <geom name="bowl_1_06" class="collision" type="mesh" mesh="spoon_bowl_1_06"/>
      <geom name="bowl_1_07" class="collision" type="mesh" mesh="spoon_bowl_1_07"/>
      <geom name="bowl_1_08" class="collision" type="mesh" mesh="spoon_bowl_1_08"/>
      <geom name="bowl_1_09" class="collision" type="mesh" mesh="spoon_bowl_1_09"/>
      <geom name="bowl_1_10" class="collision" type="mesh" mesh="spoon_bowl_1_10"/>
      <geom name="bowl_1_11" class="collision" type="mesh" mesh="spoon_bowl_1_11"/>
      <geom name="handle_visual" class="visual" type="box" size="0.002 0.006 0.065" pos="0 0 0.065" rgba="0.75 0.76 0.8 1"/>
      <geom name="bowl_visual" class="visual" type="mesh" mesh="spoon_bowl_visual" rgba="0.75 0.76 0.8 1"/>
    </body>
  </worldbody>
</mujoco>
