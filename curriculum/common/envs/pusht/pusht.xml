<!--
  PushT on a table, in MuJoCo 3.14. Plain MJCF only (no meshes, no plugins), because the
  browser playground loads this exact file with the @mujoco/mujoco 3.14 wasm build.

  Units: meters, kilograms, seconds. The table top is the plane z = 0, x and y in [-0.35, 0.35].
  The target pose of the T is the origin with yaw 0 (drawn as the green outline).

  T-block: a bar 0.20 x 0.05 m on a stem 0.05 x 0.15 m, 0.03 m thick, 0.2 kg, on planar
  joints (slide x, slide y, hinge z). Its body frame sits on its centre of mass, so the hinge
  turns it about that point: the bar's centre is 0.042857 m above it (+y), the stem's 0.057143 m
  below. Table friction is modelled as joint damping (4 N s/m on the slides, 4 * Izz/m on the
  hinge) plus a tiny frictionloss, so the block settles within about 0.05 s of the last push and
  coasts only a centimetre or two. The block never touches the table geom (contacts are
  explicit pairs), which keeps the dynamics planar and cheap.

  Pusher: a disk of radius 0.015 m on slide x / slide y with velocity actuators (kv 40,
  force limit 20 N); ctrl is the commanded velocity in m/s, |ctrl| <= 0.4.
  The only contacts are pusher-bar and pusher-stem (friction 0.5).
-->
<mujoco model="zero2robot-pusht">
  <compiler angle="radian"/>
  <option timestep="0.002" integrator="implicitfast" gravity="0 0 -9.81"/>

  <visual>
    <global offwidth="480" offheight="480"/>
  </visual>

  <default>
    <geom contype="0" conaffinity="0"/>
  </default>

  <worldbody>
    <light pos="0 0 1.5" dir="0 0 -1" directional="true"/>
    <!-- fovy 40 deg from 1 m up sees about +-0.36 m: the whole table. -->
    <camera name="top" pos="0 0 1.0" xyaxes="1 0 0 0 1 0" fovy="40"/>
    <geom name="table" type="box" size="0.35 0.35 0.005" pos="0 0 -0.02" rgba="0.93 0.93 0.9 1"/>

    <!-- Target pose: the same T at the origin, yaw 0; drawn only. -->
    <geom name="target_bar" type="box" size="0.1 0.025 0.001" pos="0 0.042857 -0.014" rgba="0.45 0.8 0.45 1"/>
    <geom name="target_stem" type="box" size="0.025 0.075 0.001" pos="0 -0.057143 -0.014" rgba="0.45 0.8 0.45 1"/>

    <body name="block" pos="0 0 0">
      <joint name="block_x" type="slide" axis="1 0 0" damping="4" frictionloss="0.02"/>
      <joint name="block_y" type="slide" axis="0 1 0" damping="4" frictionloss="0.02"/>
      <!-- Izz = 0.0010731 kg m^2 for this T about its centre of mass; damping = 4 * Izz / m. -->
      <joint name="block_yaw" type="hinge" axis="0 0 1" damping="0.021462" frictionloss="0.0001"/>
      <inertial pos="0 0 0" mass="0.2" diaginertia="0.0007 0.0007 0.0010731"/>
      <geom name="block_bar" type="box" size="0.1 0.025 0.015" pos="0 0.042857 0" rgba="0.85 0.35 0.3 1"/>
      <geom name="block_stem" type="box" size="0.025 0.075 0.015" pos="0 -0.057143 0" rgba="0.85 0.35 0.3 1"/>
    </body>

    <body name="pusher" pos="0 0 0">
      <joint name="pusher_x" type="slide" axis="1 0 0" limited="true" range="-0.34 0.34"/>
      <joint name="pusher_y" type="slide" axis="0 1 0" limited="true" range="-0.34 0.34"/>
      <geom name="pusher" type="cylinder" size="0.015 0.015" mass="0.1" rgba="0.25 0.4 0.85 1"/>
    </body>
  </worldbody>

  <contact>
    <pair geom1="pusher" geom2="block_bar" condim="3" friction="0.5 0.5"/>
    <pair geom1="pusher" geom2="block_stem" condim="3" friction="0.5 0.5"/>
  </contact>

  <actuator>
    <velocity name="pusher_vx" joint="pusher_x" kv="40" ctrllimited="true" ctrlrange="-0.4 0.4" forcelimited="true" forcerange="-20 20"/>
    <velocity name="pusher_vy" joint="pusher_y" kv="40" ctrllimited="true" ctrlrange="-0.4 0.4" forcelimited="true" forcerange="-20 20"/>
  </actuator>
</mujoco>
