<!-- Squeeze-v0 validation scene: a MuJoCo flex solid between two fingertip plates.

  A Python str.format template filled by handover_gym.envs.squeeze.model (double braces are
  literal). The plates slide along x and are driven by position actuators whose gain is the
  gripper's transmission stiffness; the object is a trilinear flex box with linear elasticity.
  MuJoCo 4 no longer integrates flex elasticity implicitly: integrator="discrete".
  Gravity is off: only the squeeze axis matters, as in the lumped model. Plates are
  frictionless (condim 1), like the ISO 3386 compression plates. -->
<mujoco model="squeeze_flex">
  <option timestep="{timestep}" integrator="discrete" gravity="0 0 0"/>
  <worldbody>
    <body name="plate_left" pos="{left_x} 0 0">
      <joint name="plate_left" type="slide" axis="1 0 0"/>
      <geom name="plate_left" type="box" size="{plate_half_t} {plate_half_y} {plate_half_z}"
            mass="0.05" condim="1"/>
    </body>
    <body name="plate_right" pos="{right_x} 0 0">
      <joint name="plate_right" type="slide" axis="1 0 0"/>
      <geom name="plate_right" type="box" size="{plate_half_t} {plate_half_y} {plate_half_z}"
            mass="0.05" condim="1"/>
    </body>
    <flexcomp name="object" type="grid" dim="3" dof="trilinear" count="{count} {count} {count}"
              spacing="{spacing_x} {spacing_y} {spacing_z}" pos="0 0 0" radius="0.0005"
              mass="{mass}">
      <elasticity young="{young}" poisson="{poisson}" damping="{damping}"/>
      <contact condim="1" solref="{solref}" solimp="0.95 0.99 0.001" selfcollide="none"/>
      <edge equality="false"/>
    </flexcomp>
  </worldbody>
  <actuator>
    <position name="plate_left" joint="plate_left" kp="{kp}" kv="{kv}"/>
    <position name="plate_right" joint="plate_right" kp="{kp}" kv="{kv}"/>
  </actuator>
</mujoco>
