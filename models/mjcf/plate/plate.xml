<!--
  Plate (graspaff object model). All numbers derive from sim/objects.py (PLATE); see README.md.

  Frame: origin at the centre of the plate's underside; +z up along the plate's axis; x, y in
  its plane. Outer radius 0.12 m, flat bottom radius 0.085 m, height 0.022 m (rim top at
  z = 0.022), shell thickness 0.005 m, rim width 0.025 m (rim inner edge at r = 0.095 m); a
  straight sloped wall joins the bottom's edge to the rim. Mass 0.018 kg (a paper plate; README.md).

  Collision: MuJoCo collides a mesh as its convex hull, so the dish is a compound of convex
  pieces: the flat bottom (a cylinder), 16 thin convex wall sectors and 16 thin convex rim
  sectors (meshes from scripts/make_meshes.py, written in the object frame, so the geoms need
  no pos/quat). A finger fits under the rim and the rim can be pinched from outside.
  Visual: one smooth revolved mesh.
  Mass properties: the <inertial> below is trimesh's exact result for the visual solid at
  uniform density scaled to 0.018 kg (printed by the inertial option of scripts/make_meshes.py; a test checks it).
-->
<mujoco model="plate">
  <include file="../common/defaults.xml"/>

  <asset>
    <mesh name="plate_visual" file="assets/plate_visual.stl"/>
    <mesh name="plate_rim_00" file="assets/plate_rim_00.stl"/>
    <mesh name="plate_wall_00" file="assets/plate_wall_00.stl"/>
    <mesh name="plate_rim_01" file="assets/plate_rim_01.stl"/>
    <mesh name="plate_wall_01" file="assets/plate_wall_01.stl"/>
    <mesh name="plate_rim_02" file="assets/plate_rim_02.stl"/>
    <mesh name="plate_wall_02" file="assets/plate_wall_02.stl"/>
    <mesh name="plate_rim_03" file="assets/plate_rim_03.stl"/>
    <mesh name="plate_wall_03" file="assets/plate_wall_03.stl"/>
    <mesh name="plate_rim_04" file="assets/plate_rim_04.stl"/>
    <mesh name="plate_wall_04" file="assets/plate_wall_04.stl"/>
    <mesh name="plate_rim_05" file="assets/plate_rim_05.stl"/>
    <mesh name="plate_wall_05" file="assets/plate_wall_05.stl"/>
    <mesh name="plate_rim_06" file="assets/plate_rim_06.stl"/>
    <mesh name="plate_wall_06" file="assets/plate_wall_06.stl"/>
    <mesh name="plate_rim_07" file="assets/plate_rim_07.stl"/>
    <mesh name="plate_wall_07" file="assets/plate_wall_07.stl"/>
    <mesh name="plate_rim_08" file="assets/plate_rim_08.stl"/>
    <mesh name="plate_wall_08" file="assets/plate_wall_08.stl"/>
    <mesh name="plate_rim_09" file="assets/plate_rim_09.stl"/>
    <mesh name="plate_wall_09" file="assets/plate_wall_09.stl"/>
    <mesh name="plate_rim_10" file="assets/plate_rim_10.stl"/>
    <mesh name="plate_wall_10" file="assets/plate_wall_10.stl"/>
    <mesh name="plate_rim_11" file="assets/plate_rim_11.stl"/>
    <mesh name="plate_wall_11" file="assets/plate_wall_11.stl"/>
    <mesh name="plate_rim_12" file="assets/plate_rim_12.stl"/>
    <mesh name="plate_wall_12" file="assets/plate_wall_12.stl"/>
    <mesh name="plate_rim_13" file="assets/plate_rim_13.stl"/>
    <mesh name="plate_wall_13" file="assets/plate_wall_13.stl"/>
    <mesh name="plate_rim_14" file="assets/plate_rim_14.stl"/>
    <mesh name="plate_wall_14" file="assets/plate_wall_14.stl"/>
    <mesh name="plate_rim_15" file="assets/plate_rim_15.stl"/>
    <mesh name="plate_wall_15" file="assets/plate_wall_15.stl"/>
  </asset>

  <worldbody>
    <body name="plate">
      <inertial pos="0 0 0.0100587493" mass="0.018" fullinertia="6.67943678e-05 6.67943678e-05 0.000131319591 0 0 0"/>
      <geom name="bottom" class="collision" type="cylinder" size="0.085 0.0025" pos="0 0 0.0025"/>
      <geom name="rim_00" class="collision" type="mesh" mesh="plate_rim_00"/>
      <geom name="wall_00" class="collision" type="mesh" mesh="plate_wall_00"/>
      <geom name="rim_01" class="collision" type="mesh" mesh="plate_rim_01"/>
      <geom name="wall_01" class="collision" type="mesh" mesh="plate_wall_01"/>
      <geom name="rim_02" class="collision" type="mesh" mesh="plate_rim_02"/>
      <geom name="wall_02" class="collision" type="mesh" mesh="plate_wall_02"/>
      <geom name="rim_03" class="collision" type="mesh" mesh="plate_rim_03"/>
      <geom name="wall_03" class="collision" type="mesh" mesh="plate_wall_03"/>
      <geom name="rim_04" class="collision" type="mesh" mesh="plate_rim_04"/>
      <geom name="wall_04" class="collision" type="mesh" mesh="plate_wall_04"/>
      <geom name="rim_05" class="collision" type="mesh" mesh="plate_rim_05"/>
      <geom name="wall_05" class="collision" type="mesh" mesh="plate_wall_05"/>
      <geom name="rim_06" class="collision" type="mesh" mesh="plate_rim_06"/>
      <geom name="wall_06" class="collision" type="mesh" mesh="plate_wall_06"/>
      <geom name="rim_07" class="collision" type="mesh" mesh="plate_rim_07"/>
      <geom name="wall_07" class="collision" type="mesh" mesh="plate_wall_07"/>
      <geom name="rim_08" class="collision" type="mesh" mesh="plate_rim_08"/>
      <geom name="wall_08" class="collision" type="mesh" mesh="plate_wall_08"/>
      <geom name="rim_09" class="collision" type="mesh" mesh="plate_rim_09"/>
      <geom name="wall_09" class="collision" type="mesh" mesh="plate_wall_09"/>
      <geom name="rim_10" class="collision" type="mesh" mesh="plate_rim_10"/>
      <geom name="wall_10" class="collision" type="mesh" mesh="plate_wall_10"/>
      <geom name="rim_11" class="collision" type="mesh" mesh="plate_rim_11"/>
      <geom name="wall_11" class="collision" type="mesh" mesh="plate_wall_11"/>
      <geom name="rim_12" class="collision" type="mesh" mesh="plate_rim_12"/>
      <geom name="wall_12" class="collision" type="mesh" mesh="plate_wall_12"/>
      <geom name="rim_13" class="collision" type="mesh" mesh="plate_rim_13"/>
      <geom name="wall_13" class="collision" type="mesh" mesh="plate_wall_13"/>
      <geom name="rim_14" class="collision" type="mesh" mesh="plate_rim_14"/>
      <geom name="wall_14" class="collision" type="mesh" mesh="plate_wall_14"/>
      <geom name="rim_15" class="collision" type="mesh" mesh="plate_rim_15"/>
      <geom name="wall_15" class="collision" type="mesh" mesh="plate_wall_15"/>
      <geom name="plate_visual" class="visual" type="mesh" mesh="plate_visual" rgba="0.93 0.93 0.9 1"/>
    </body>
  </worldbody>
</mujoco>
