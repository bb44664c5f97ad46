<!-- Squeeze-v0's lumped model stepped in MuJoCo (model="lumped-mujoco", a cross-check).

  A Python str.format template filled by handover_gym.envs.squeeze.model. The fingertips are
  slide joints driven by position actuators (gain: the gripper's transmission stiffness, or
  a stiff servo for rigid grippers); the object is the lumped viscoelastic force law, applied
  to the two fingertip joints through qfrc_applied at every step. No gravity: only the
  squeeze axis matters. -->
<mujoco model="squeeze_lumped">
  <option timestep="{timestep}" integrator="implicitfast" gravity="0 0 0"/>
  <worldbody>
    <body name="plate_left" pos="{left_x} 0 0">
      <joint name="plate_left" type="slide" axis="1 0 0"/>
      <geom name="plate_left" type="box" size="0.005 0.02 0.02" mass="{plate_mass}"
            contype="0" conaffinity="0"/>
    </body>
    <body name="plate_right" pos="{right_x} 0 0">
      <joint name="plate_right" type="slide" axis="1 0 0"/>
      <geom name="plate_right" type="box" size="0.005 0.02 0.02" mass="{plate_mass}"
            contype="0" conaffinity="0"/>
    </body>
  </worldbody>
  <actuator>
    <position name="plate_left" joint="plate_left" kp="{kp}" kv="{kv}"/>
    <position name="plate_right" joint="plate_right" kp="{kp}" kv="{kv}"/>
  </actuator>
</mujoco>
