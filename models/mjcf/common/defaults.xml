<!--
  Shared MuJoCo defaults for every graspaff model (hand and objects).

  Include it at the TOP LEVEL of a model file:  <include file="../common/defaults.xml"/>
  (dm_control.mjcf resolves only top-level includes, so never put it inside <default>).

  Contact model of docs/spec.md §7: condim 4 (sliding + torsional friction), sliding friction 1.0,
  a contact solref stiffer than MuJoCo's default 0.02 s (a 0.6 kg hammer sank into soft contacts
  and rolled out of the grasp in the prototype). The cone/impratio/timestep live in options.xml.

  It also fixes the compiler conventions every model shares (angles in radians, autolimits), so
  that dm_control.mjcf can attach models to one another without compiler conflicts.

  Classes
    collision  object collision geoms. priority 1: where an object geom touches the hand, the
               object's friction/condim/solref are used (an object that documents another
               friction overrides it on its own geoms). contype 1, conaffinity 3: collides with
               the hand (contype 2) and with other objects.
    skin       hand collision geoms: contype 2, conaffinity 0, so the hand never collides with
               itself (fingers may overlap near the joints), only with objects.
    visual     render-only geoms: no collision, no mass (density 0), group 2.
  Collision geoms are in group 3 (hidden by default in the viewer), visual ones in group 2.
-->
<mujoco>
  <compiler angle="radian" autolimits="true"/>
  <default>
    <default class="collision">
      <geom group="3" contype="1" conaffinity="3" condim="4" priority="1"
            friction="1.0 0.005 0.0001" solref="0.005 1" solimp="0.95 0.99 0.001 0.5 2"
            rgba="0.6 0.3 0.3 1"/>
    </default>
    <default class="skin">
      <geom group="3" contype="2" conaffinity="0" condim="4" priority="0"
            friction="1.0 0.005 0.0001" solref="0.005 1" solimp="0.95 0.99 0.001 0.5 2"
            density="1000" rgba="0.85 0.7 0.6 1"/>
    </default>
    <default class="visual">
      <geom group="2" contype="0" conaffinity="0" density="0" rgba="0.8 0.8 0.8 1"/>
    </default>
  </default>
</mujoco>
