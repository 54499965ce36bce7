<!-- geometry/sprung-conveyor.json as an MJCF model, for benchmarks/mujoco/bench.c (timing
     only).

     The carriage is a free body: 56 kg, inertia about O (its mass centre), body axes. Each of
     the four 6 kg magnet modules is a child body whose frame origin is the joint's position
     in the carriage's frame, on a slide joint along the carriage's z axis with the file's
     stiffness (8840 N/m), damping (211 N s/m) and rest (springref = -0.0155 m; the joint
     coordinate is 0 at the body's pos, as in the file). Mass centre at the module's origin,
     inertia about it (diagonal in the file, so diaginertia is the same tensor). Free joint:
     a quaternion, so nq = 7 + 4 = 11, nv = 6 + 4 = 10 (our coordinates: 10 with Cardan
     angles). The file's twelve points are sites on their bodies (the benchmark's optional
     point-force variant applies a force at each); sites carry no mass. No geoms, so no
     contacts; no actuators; default gravity (0, 0, -9.81). -->
<mujoco model="sprung-conveyor">
  <compiler angle="radian" inertiafromgeom="false"/>
  <option gravity="0 0 -9.81"/>
  <default>
    <joint type="slide" axis="0 0 1" stiffness="8840.0" damping="211.0" springref="-0.0155"/>
  </default>
  <worldbody>
    <body name="vehicle">
      <freejoint name="vehicle"/>
      <inertial pos="0 0 0" mass="56.0" diaginertia="7.75 7.86 14.39"/>
      <site name="barrier_front_left" pos="0.55 0.5 -0.08"/>
      <site name="barrier_front_right" pos="0.55 -0.5 -0.08"/>
      <site name="barrier_rear_left" pos="-0.55 0.5 -0.08"/>
      <site name="barrier_rear_right" pos="-0.55 -0.5 -0.08"/>
      <body name="module_front_left" pos="0.5 0.5 -0.08">
        <joint name="module_front_left"/>
        <inertial pos="0 0 0" mass="6.0" diaginertia="0.01 0.05 0.05"/>
        <site name="magnet_front_left" pos="0 0 0"/>
        <site name="motor_front_left" pos="0 0 0"/>
      </body>
      <body name="module_front_right" pos="0.5 -0.5 -0.08">
        <joint name="module_front_right"/>
        <inertial pos="0 0 0" mass="6.0" diaginertia="0.01 0.05 0.05"/>
        <site name="magnet_front_right" pos="0 0 0"/>
        <site name="motor_front_right" pos="0 0 0"/>
      </body>
      <body name="module_rear_left" pos="-0.5 0.5 -0.08">
        <joint name="module_rear_left"/>
        <inertial pos="0 0 0" mass="6.0" diaginertia="0.01 0.05 0.05"/>
        <site name="magnet_rear_left" pos="0 0 0"/>
        <site name="motor_rear_left" pos="0 0 0"/>
      </body>
      <body name="module_rear_right" pos="-0.5 -0.5 -0.08">
        <joint name="module_rear_right"/>
        <inertial pos="0 0 0" mass="6.0" diaginertia="0.01 0.05 0.05"/>
        <site name="magnet_rear_right" pos="0 0 0"/>
        <site name="motor_rear_right" pos="0 0 0"/>
      </body>
    </body>
  </worldbody>
</mujoco>
