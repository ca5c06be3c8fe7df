<!--
  graspaff anthropomorphic RIGHT hand (adult size), free of any arm.

  Frame (body "palm" and site "hand_frame" coincide; docs/spec.md §2 as the project
  decided it): origin at the centre of the wrist end of the palm ON the palmar skin surface;
  +z out of the palm (approach direction); +x from the wrist toward the middle finger's knuckle;
  +y = z cross x, which for a right hand points toward the LITTLE finger (the thumb is on -y).
  Units: metres, kilograms, radians. Sizes: palm 9 cm (x) x 8 cm (y) x 2.5 cm (z, z in
  [-0.025, 0]); fingers (knuckle to tip) index 8.5, middle 9.0, ring 8.6, little 7.0 cm; thumb
  11.6 cm from its carpometacarpal joint to the tip. Collision: capsules and one box (class "skin"), visual
  copies in class "visual_skin". Masses from density 1000 kg/m^3 (about 0.33 kg in all).

  20 joints and 20 position servos (same names): per finger <f>_abd (abduction about the palm
  normal), <f>_mcp, <f>_pip, <f>_dip (flexion, positive curls toward +z); thumb thumb_cmc_abd
  (palmar abduction: lifts the thumb out of the palm plane), thumb_cmc_flex (swings it across the
  palm toward the fingers), thumb_mcp, thumb_ip. Servo force limits (forcerange, N m): MCP 1.8,
  PIP 1.05, DIP 0.5, abduction 0.75, thumb CMC 3.0 / 3.0, thumb MCP 1.5, IP 0.75; i.e. about
  21 N at an extended index fingertip and 28 N at the thumb tip (see README.md). Stiff servo
  gains (kp) were needed for a fingertip grasp of the hammer to resist its perturbations.

  The hand has NO free joint and no mocap body: sim/scene.py adds the free joint to the
  attachment frame and welds it to a mocap body (a free joint is only legal at the top level).
-->
<mujoco model="hand">
  <include file="../common/defaults.xml"/>

  <default>
    <default class="visual_skin">
      <geom group="2" contype="0" conaffinity="0" density="0" rgba="0.87 0.72 0.62 1"/>
    </default>
    <default class="abd">
      <joint axis="0 0 1" range="-0.3 0.3" damping="0.1" armature="0.0002"/>
      <position kp="20" forcerange="-0.75 0.75" inheritrange="1"/>
    </default>
    <default class="mcp">
      <joint axis="0 -1 0" range="-0.3 1.6" damping="0.3" armature="0.0002"/>
      <position kp="40" forcerange="-1.8 1.8" inheritrange="1"/>
    </default>
    <default class="pip">
      <joint axis="0 -1 0" range="0 1.8" damping="0.15" armature="0.0002"/>
      <position kp="25" forcerange="-1.05 1.05" inheritrange="1"/>
    </default>
    <default class="dip">
      <joint axis="0 -1 0" range="0 1.5" damping="0.08" armature="0.0002"/>
      <position kp="15" forcerange="-0.5 0.5" inheritrange="1"/>
    </default>
    <default class="thumb_abd">
      <joint axis="0 -1 0" range="0 1.5" damping="0.4" armature="0.0003"/>
      <position kp="75" forcerange="-3 3" inheritrange="1"/>
    </default>
    <default class="thumb_flex">
      <joint axis="0 0 1" range="-0.9 1.2" damping="0.8" armature="0.0003"/>
      <position kp="50" forcerange="-3 3" inheritrange="1"/>
    </default>
    <default class="thumb_mcp">
      <joint axis="0 0 1" range="-0.2 1.0" damping="0.6" armature="0.0002"/>
      <position kp="30" forcerange="-1.5 1.5" inheritrange="1"/>
    </default>
    <default class="thumb_ip">
      <joint axis="0 0 1" range="-0.2 1.3" damping="0.3" armature="0.0002"/>
      <position kp="20" forcerange="-0.75 0.75" inheritrange="1"/>
    </default>
  </default>

  <worldbody>
    <body name="palm">
      <site name="hand_frame" pos="0 0 0" size="0.004" rgba="1 0 0 1"/>
      <geom name="palm" class="skin" type="box" pos="0.045 0 -0.0125" size="0.045 0.04 0.0125"/>
      <geom class="visual_skin" type="box" pos="0.045 0 -0.0125" size="0.045 0.04 0.0125"/>
      <body name="index_proximal" pos="0.088 -0.0285 -0.0095">
        <joint name="index_abd" class="abd"/>
        <joint name="index_mcp" class="mcp"/>
        <geom name="index_proximal" class="skin" type="capsule" fromto="0 0 0 0.04 0 0" size="0.0095"/>
        <geom class="visual_skin" type="capsule" fromto="0 0 0 0.04 0 0" size="0.0095"/>
        <body name="index_middle" pos="0.04 0 0">
          <joint name="index_pip" class="pip"/>
          <geom name="index_middle" class="skin" type="capsule" fromto="0 0 0 0.025 0 0" size="0.0085"/>
          <geom class="visual_skin" type="capsule" fromto="0 0 0 0.025 0 0" size="0.0085"/>
          <body name="index_distal" pos="0.025 0 0">
            <joint name="index_dip" class="dip"/>
            <geom name="index_distal" class="skin" type="capsule" fromto="0 0 0 0.0122 0 0" size="0.0078"/>
            <geom class="visual_skin" type="capsule" fromto="0 0 0 0.0122 0 0" size="0.0078"/>
            <site name="index_tip" pos="0.0122 0 0.0078" size="0.002"/>
          </body>
        </body>
      </body>
      <body name="middle_proximal" pos="0.09 -0.0095 -0.0095">
        <joint name="middle_abd" class="abd"/>
        <joint name="middle_mcp" class="mcp"/>
        <geom name="middle_proximal" class="skin" type="capsule" fromto="0 0 0 0.043 0 0" size="0.0095"/>
        <geom class="visual_skin" type="capsule" fromto="0 0 0 0.043 0 0" size="0.0095"/>
        <body name="middle_middle" pos="0.043 0 0">
          <joint name="middle_pip" class="pip"/>
          <geom name="middle_middle" class="skin" type="capsule" fromto="0 0 0 0.027 0 0" size="0.0085"/>
          <geom class="visual_skin" type="capsule" fromto="0 0 0 0.027 0 0" size="0.0085"/>
          <body name="middle_distal" pos="0.027 0 0">
            <joint name="middle_dip" class="dip"/>
            <geom name="middle_distal" class="skin" type="capsule" fromto="0 0 0 0.0122 0 0" size="0.0078"/>
            <geom class="visual_skin" type="capsule" fromto="0 0 0 0.0122 0 0" size="0.0078"/>
            <site name="middle_tip" pos="0.0122 0 0.0078" size="0.002"/>
          </body>
        </body>
      </body>
      <body name="ring_proximal" pos="0.088 0.0095 -0.0095">
        <joint name="ring_abd" class="abd"/>
        <joint name="ring_mcp" class="mcp"/>
        <geom name="ring_proximal" class="skin" type="capsule" fromto="0 0 0 0.04 0 0" size="0.0092"/>
        <geom class="visual_skin" type="capsule" fromto="0 0 0 0.04 0 0" size="0.0092"/>
        <body name="ring_middle" pos="0.04 0 0">
          <joint name="ring_pip" class="pip"/>
          <geom name="ring_middle" class="skin" type="capsule" fromto="0 0 0 0.026 0 0" size="0.0082"/>
          <geom class="visual_skin" type="capsule" fromto="0 0 0 0.026 0 0" size="0.0082"/>
          <body name="ring_distal" pos="0.026 0 0">
            <joint name="ring_dip" class="dip"/>
            <geom name="ring_distal" class="skin" type="capsule" fromto="0 0 0 0.0125 0 0" size="0.0075"/>
            <geom class="visual_skin" type="capsule" fromto="0 0 0 0.0125 0 0" size="0.0075"/>
            <site name="ring_tip" pos="0.0125 0 0.0075" size="0.002"/>
          </body>
        </body>
      </body>
      <body name="little_proximal" pos="0.082 0.0285 -0.009">
        <joint name="little_abd" class="abd"/>
        <joint name="little_mcp" class="mcp"/>
        <geom name="little_proximal" class="skin" type="capsule" fromto="0 0 0 0.032 0 0" size="0.0085"/>
        <geom class="visual_skin" type="capsule" fromto="0 0 0 0.032 0 0" size="0.0085"/>
        <body name="little_middle" pos="0.032 0 0">
          <joint name="little_pip" class="pip"/>
          <geom name="little_middle" class="skin" type="capsule" fromto="0 0 0 0.02 0 0" size="0.0078"/>
          <geom class="visual_skin" type="capsule" fromto="0 0 0 0.02 0 0" size="0.0078"/>
          <body name="little_distal" pos="0.02 0 0">
            <joint name="little_dip" class="dip"/>
            <geom name="little_distal" class="skin" type="capsule" fromto="0 0 0 0.011 0 0" size="0.007"/>
            <geom class="visual_skin" type="capsule" fromto="0 0 0 0.011 0 0" size="0.007"/>
            <site name="little_tip" pos="0.011 0 0.007" size="0.002"/>
          </body>
        </body>
      </body>
      <body name="thumb_metacarpal" pos="0.025 -0.027 -0.013" euler="0 0 -0.9">
        <joint name="thumb_cmc_abd" class="thumb_abd"/>
        <joint name="thumb_cmc_flex" class="thumb_flex"/>
        <geom name="thumb_metacarpal" class="skin" type="capsule" fromto="0 0 0 0.047 0 0" size="0.012"/>
        <geom class="visual_skin" type="capsule" fromto="0 0 0 0.047 0 0" size="0.012"/>
        <body name="thumb_proximal" pos="0.047 0 0">
          <joint name="thumb_mcp" class="thumb_mcp"/>
          <geom name="thumb_proximal" class="skin" type="capsule" fromto="0 0 0 0.036 0 0" size="0.0105"/>
          <geom class="visual_skin" type="capsule" fromto="0 0 0 0.036 0 0" size="0.0105"/>
          <body name="thumb_distal" pos="0.036 0 0">
            <joint name="thumb_ip" class="thumb_ip"/>
            <geom name="thumb_distal" class="skin" type="capsule" fromto="0 0 0 0.024 0 0" size="0.009"/>
            <geom class="visual_skin" type="capsule" fromto="0 0 0 0.024 0 0" size="0.009"/>
            <site name="thumb_tip" pos="0.024 0.009 0" size="0.002"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="index_abd" joint="index_abd" class="abd"/>
    <position name="index_mcp" joint="index_mcp" class="mcp"/>
    <position name="index_pip" joint="index_pip" class="pip"/>
    <position name="index_dip" joint="index_dip" class="dip"/>
    <position name="middle_abd" joint="middle_abd" class="abd"/>
    <position name="middle_mcp" joint="middle_mcp" class="mcp"/>
    <position name="middle_pip" joint="middle_pip" class="pip"/>
    <position name="middle_dip" joint="middle_dip" class="dip"/>
    <position name="ring_abd" joint="ring_abd" class="abd"/>
    <position name="ring_mcp" joint="ring_mcp" class="mcp"/>
    <position name="ring_pip" joint="ring_pip" class="pip"/>
    <position name="ring_dip" joint="ring_dip" class="dip"/>
    <position name="little_abd" joint="little_abd" class="abd"/>
    <position name="little_mcp" joint="little_mcp" class="mcp"/>
    <position name="little_pip" joint="little_pip" class="pip"/>
    <position name="little_dip" joint="little_dip" class="dip"/>
    <position name="thumb_cmc_abd" joint="thumb_cmc_abd" class="thumb_abd"/>
    <position name="thumb_cmc_flex" joint="thumb_cmc_flex" class="thumb_flex"/>
    <position name="thumb_mcp" joint="thumb_mcp" class="thumb_mcp"/>
    <position name="thumb_ip" joint="thumb_ip" class="thumb_ip"/>
  </actuator>
</mujoco>
