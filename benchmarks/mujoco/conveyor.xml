<!-- geometry/conveyor.json as an MJCF model, for benchmarks/mujoco/bench.c (timing only).

     The vehicle is one free body: 80 kg, inertia about O, which is its mass centre, in body
     axes (the file's tensor is diagonal, so diaginertia is the same tensor). MuJoCo's free
     joint takes a quaternion: nq = 7, nv = 6 (world-frame translation, body-frame rotation),
     where our coordinates are Cardan angles. The file's twelve points are sites (the
     benchmark's optional point-force variant applies a force at each); sites carry no mass.
     No geoms, so no contacts; no actuators; default gravity (0, 0, -9.81). -->
<mujoco model="conveyor">
  <compiler angle="radian" inertiafromgeom="false"/>
  <option gravity="0 0 -9.81"/>
  <worldbody>
    <body name="vehicle">
      <freejoint name="vehicle"/>
      <inertial pos="0 0 0" mass="80.0" diaginertia="13.91 14.06 26.49"/>
      <site name="magnet_front_left" pos="0.5 0.5 -0.08"/>
      <site name="magnet_front_right" pos="0.5 -0.5 -0.08"/>
      <site name="magnet_rear_left" pos="-0.5 0.5 -0.08"/>
      <site name="magnet_rear_right" pos="-0.5 -0.5 -0.08"/>
      <site name="motor_front_left" pos="0.5 0.5 -0.08"/>
      <site name="motor_front_right" pos="0.5 -0.5 -0.08"/>
      <site name="motor_rear_left" pos="-0.5 0.5 -0.08"/>
      <site name="motor_rear_right" pos="-0.5 -0.5 -0.08"/>
      <site name="barrier_front_left" pos="0.55 0.5 -0.08"/>
      <site name="barrier_front_right" pos="0.55 -0.5 -0.08"/>
      <site name="barrier_rear_left" pos="-0.55 0.5 -0.08"/>
      <site name="barrier_rear_right" pos="-0.55 -0.5 -0.08"/>
    </body>
  </worldbody>
</mujoco>
