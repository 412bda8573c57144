<!-- Ego car: a wheeled car with contact dynamics (today's car: 1520 kg, wheelbase 2.7 m).
     Frame: x forward, y left, z up; the origin is the centre of gravity projected on the ground
     and the 4.5 m x 1.8 m footprint is centred on it. mjcf_scenes/builder.py rebuilds other
     cars from this file (axle positions, track, wheel radius, mass and inertia, steering range,
     drive), from the real parameters of hrl_mujoco/vehicle.py.
     Every number below that is a modelling choice says why. Units: SI, angles in radians. -->
<mujoco model="ego">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="chassis">
      <!-- Chassis collides with other cars (bit 2) but never with its own wheels (bit 1). -->
      <geom type="box" contype="2" conaffinity="2" condim="3" friction="0.6" rgba="0.15 0.6 0.25 1"/>
    </default>
    <default class="wheel">
      <!-- Ellipsoid wheels: they turn the car at the kinematic bicycle's yaw rate within 1%; on
           cylinders the steering servo holds the wheels short of its command and the car
           turns 9 to 15% less (docs/DESIGN.md 6). contype/conaffinity 0: a tyre
           touches the ground only through its explicit contact pair (mjcf_scenes/builder.py),
           whose softness and friction are the tyre model's. -->
      <geom type="ellipsoid" size="0.33 0.12 0.33" contype="0" conaffinity="0" condim="3"
            friction="1.0 0.005 0.0001" mass="20" rgba="0.1 0.1 0.1 1"/>
      <!-- frictionloss 18 N m per wheel is rolling resistance: 0.015 * 1520 kg * g * 0.33 m / 4.
           armature stands in for the rotating driveline inertia. -->
      <joint type="hinge" axis="0 1 0" damping="0.5" frictionloss="18" armature="0.05"/>
    </default>
    <default class="suspension">
      <!-- Slide joint: 1500 kg on four springs of 60 kN/m gives ~1.4 Hz body bounce, a normal car;
           springref -0.061 m puts the static equilibrium (3.7 kN per corner) at q = 0.
           Damping 4 kN s/m is about 0.5 of critical per corner. -->
      <joint type="slide" axis="0 0 1" range="-0.08 0.08" stiffness="60000" damping="4000"
             springref="-0.061" armature="1"/>
    </default>
    <default class="steer">
      <joint type="hinge" axis="0 0 1" range="-0.6 0.6" damping="10" armature="0.5"/>
    </default>
    <default class="visual">
      <!-- density 0: visual geoms add no mass. -->
      <geom contype="0" conaffinity="0" group="2" density="0"/>
    </default>
  </default>

  <worldbody>
    <body name="chassis" pos="0 0 0">
      <!-- 4.5 m x 1.8 m footprint, 1.4 m tall; 1420 kg chassis + 4 x (20 kg wheel + 5 kg knuckle) = 1520 kg. -->
      <geom name="chassis_body" class="chassis" size="2.25 0.9 0.35" pos="0 0 0.7" mass="1420"/>
      <geom name="chassis_cabin" class="visual" type="box" size="1.2 0.8 0.25" pos="-0.2 0 1.3"
            rgba="0.2 0.7 0.3 1"/>
      <site name="chassis_imu" pos="0 0 0.7"/>
      <camera name="chase" mode="trackcom" pos="-12 0 5" xyaxes="0 -1 0 0.38 0 0.92"/>
      <camera name="driver" pos="0.3 0 1.5" xyaxes="0 -1 0 0 0 1"/>
      <!-- Top-down view that follows the ego: 12 m ahead of it and 1.75 m to the left (the lane
           line, when the ego is in the right lane), 45 m up: about 50 m of road in view. -->
      <camera name="top" mode="trackcom" pos="12 1.75 45" xyaxes="1 0 0 0 1 0" fovy="55"/>

      <!-- Wheelbase 2.7 m (x = +-1.35), track 1.6 m (y = +-0.8). -->
      <body name="front_left_knuckle" pos="1.35 0.8 0.33">
        <inertial pos="0 0 0" mass="5" diaginertia="0.05 0.05 0.05"/>
        <joint name="front_left_suspension" class="suspension"/>
        <joint name="front_left_steer" class="steer"/>
        <body name="front_left_wheel">
          <joint name="front_left_spin" class="wheel"/>
          <geom name="front_left_tyre" class="wheel"/>
        </body>
      </body>
      <body name="front_right_knuckle" pos="1.35 -0.8 0.33">
        <inertial pos="0 0 0" mass="5" diaginertia="0.05 0.05 0.05"/>
        <joint name="front_right_suspension" class="suspension"/>
        <joint name="front_right_steer" class="steer"/>
        <body name="front_right_wheel">
          <joint name="front_right_spin" class="wheel"/>
          <geom name="front_right_tyre" class="wheel"/>
        </body>
      </body>
      <body name="rear_left_knuckle" pos="-1.35 0.8 0.33">
        <inertial pos="0 0 0" mass="5" diaginertia="0.05 0.05 0.05"/>
        <joint name="rear_left_suspension" class="suspension"/>
        <body name="rear_left_wheel">
          <joint name="rear_left_spin" class="wheel"/>
          <geom name="rear_left_tyre" class="wheel"/>
        </body>
      </body>
      <body name="rear_right_knuckle" pos="-1.35 -0.8 0.33">
        <inertial pos="0 0 0" mass="5" diaginertia="0.05 0.05 0.05"/>
        <joint name="rear_right_suspension" class="suspension"/>
        <body name="rear_right_wheel">
          <joint name="rear_right_spin" class="wheel"/>
          <geom name="rear_right_tyre" class="wheel"/>
        </body>
      </body>
    </body>
  </worldbody>

  <tendon>
    <!-- Mean of the front steering angles: one steering command drives both wheels. -->
    <fixed name="steering">
      <joint joint="front_left_steer" coef="0.5"/>
      <joint joint="front_right_steer" coef="0.5"/>
    </fixed>
    <!-- The driven wheels as open differentials: one torque, shared equally by the wheels of an
         axle (coef 1 each). This car drives the rear axle; the builder sets the front/rear
         shares of other cars. -->
    <fixed name="drive">
      <joint joint="rear_left_spin" coef="1"/>
      <joint joint="rear_right_spin" coef="1"/>
    </fixed>
  </tendon>

  <equality>
    <!-- Parallel steering (no Ackermann): the lane-change angles are small (< 0.15 rad). -->
    <joint name="steer_link" joint1="front_left_steer" joint2="front_right_steer"/>
  </equality>

  <actuator>
    <!-- steer: target front-wheel angle [rad]; a stiff servo, the steering rate limit lives in the
         lateral controller. kp 20000 N m/rad with the knuckle damping settles in ~0.05 s. -->
    <position name="steer" tendon="steering" kp="20000" dampratio="1" ctrlrange="-0.6 0.6"/>
    <!-- throttle: fraction 0..1 of the peak drive torque, 1200 N m at the rear axle: the tendon
         applies the motor force to each wheel, so gear 600 N m per wheel. 1200 N m / 0.33 m /
         1520 kg = 2.4 m/s^2 peak: half the traction limit of the driven axle (~0.5 * 1520 kg *
         g * mu = 7.5 kN, 4.9 m/s^2), so the car does not spin its wheels or hop (docs/DESIGN.md 6). -->
    <motor name="throttle" tendon="drive" gear="600" ctrlrange="0 1"/>
    <!-- The brakes are dry friction on each spin joint (its frictionloss, written every control
         period by hrl_mujoco/chassis.py from the pedal): a torque up to the brake's maximum that
         opposes the wheel's spin, never reverses it and holds the car at standstill. The ABS
         works through these braking-only wheel-speed servos (kv 1000 N m s/rad: 1500 N m of
         brake torque costs 1.5 rad/s of tracking error; 5000 chattered below 3 m/s); their
         target spin and torque cap are written by the same module (cap 0 while the ABS is idle;
         MuJoCo needs a non-empty range here). -->
    <velocity name="abs_front_left" joint="front_left_spin" kv="1000" ctrlrange="-1000 1000"
              forcelimited="true" forcerange="-1 0"/>
    <velocity name="abs_front_right" joint="front_right_spin" kv="1000" ctrlrange="-1000 1000"
              forcelimited="true" forcerange="-1 0"/>
    <velocity name="abs_rear_left" joint="rear_left_spin" kv="1000" ctrlrange="-1000 1000"
              forcelimited="true" forcerange="-1 0"/>
    <velocity name="abs_rear_right" joint="rear_right_spin" kv="1000" ctrlrange="-1000 1000"
              forcelimited="true" forcerange="-1 0"/>
  </actuator>

  <!-- No accelerometer: it forces an extra dynamics pass every step (~15% of the step time);
       accelerations and jerk are differenced from velocities at the control rate instead. -->
  <sensor>
    <velocimeter name="chassis_velocity" site="chassis_imu"/>
    <gyro name="chassis_gyro" site="chassis_imu"/>
  </sensor>
</mujoco>
