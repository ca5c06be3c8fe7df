<!--
  Simulation options of the grasp test (docs/spec.md §7), set ONCE here and included at the top
  level of every scene (models/mjcf/*/scene.xml and the arena sim/scene.py composes into).

  - timestep 2 ms; elliptic friction cones with impratio 10 (impratio 1 or a pyramidal cone let a
    power-wrapped hammer slip in the prototype).
  - implicitfast integrator: the finger position servos act on light phalanges; implicit
    treatment of the actuator/joint damping keeps them stable at 2 ms.
  - gravity 0: the protocol turns object gravity off and the hand hangs on a mocap weld, so no
    body needs gravity; the perturbation forces of the test replace the object's weight.
-->
<mujoco>
  <option timestep="0.002" cone="elliptic" impratio="10" integrator="implicitfast"
          gravity="0 0 0"/>
</mujoco>
