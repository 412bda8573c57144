<!-- Traffic car: a rigid car body on a slide joint along the road (x), driven by a velocity servo.
     Simpler than the ego car (1 degree of freedom instead of 16) because the traffic follows a
     script; it still has mass and collides physically with the ego car and other traffic.
     The parked obstacle is the same model with a target speed of zero. Units: SI. -->
<mujoco model="traffic_car">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="body">
      <!-- Bit 2: cars collide with cars; the body floats 0.35 m above the road, so it never touches
           the ground (bit 1) and needs no wheels in contact. -->
      <geom type="box" contype="2" conaffinity="2" condim="3" friction="0.6"/>
    </default>
    <default class="visual">
      <!-- density 0: visual geoms add no mass. -->
      <geom contype="0" conaffinity="0" group="2" density="0"/>
    </default>
  </default>

  <worldbody>
    <body name="body" pos="0 0 0">
      <joint name="drive" type="slide" axis="1 0 0" damping="0"/>
      <geom name="chassis" class="body" size="2.25 0.9 0.35" pos="0 0 0.7" mass="1500"
            rgba="0.9 0.75 0.1 1"/>
      <geom name="cabin" class="visual" type="box" size="1.2 0.8 0.25" pos="-0.2 0 1.3"
            rgba="0.95 0.85 0.2 1"/>
      <geom name="wheel_front_left" class="visual" type="cylinder" size="0.33 0.1"
            pos="1.35 0.8 0.33" euler="1.5708 0 0" rgba="0.1 0.1 0.1 1"/>
      <geom name="wheel_front_right" class="visual" type="cylinder" size="0.33 0.1"
            pos="1.35 -0.8 0.33" euler="1.5708 0 0" rgba="0.1 0.1 0.1 1"/>
      <geom name="wheel_rear_left" class="visual" type="cylinder" size="0.33 0.1"
            pos="-1.35 0.8 0.33" euler="1.5708 0 0" rgba="0.1 0.1 0.1 1"/>
      <geom name="wheel_rear_right" class="visual" type="cylinder" size="0.33 0.1"
            pos="-1.35 -0.8 0.33" euler="1.5708 0 0" rgba="0.1 0.1 0.1 1"/>
    </body>
  </worldbody>

  <actuator>
    <!-- Velocity servo [m/s]: kv 3000 N s/m on 1500 kg is a 0.5 s speed time constant; the force
         cap 6 kN (0.4 g) is what tyres could give, so a push by the ego car moves it. -->
    <velocity name="speed" joint="drive" kv="3000" forcerange="-6000 6000" ctrlrange="0 30"/>
  </actuator>
</mujoco>
