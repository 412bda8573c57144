<!-- Road world: physics options, ground with tyre friction, light, top-down camera.
     The builder (mjcf_scenes/builder.py) sizes the ground, adds the lane markings for the chosen
     road length and lane count, and attaches the cars. Units: SI, angles in radians. -->
<mujoco model="lane_change">
  <compiler angle="radian" autolimits="true"/>
  <!-- dt 0.005 s, implicitfast, Newton: the settings that matched the kinematic bicycle on these
       machines (docs/DESIGN.md 6). Elliptic friction cone: with it each tyre contact's friction
       rows get their own softness (the pair's solreffriction), which is how the tyres build
       their forces up with slip (hrl_mujoco/chassis.py); the pyramidal cone ignores
       solreffriction. impratio is rewritten every control period by the same module. -->
  <option timestep="0.005" integrator="implicitfast" solver="Newton" cone="elliptic"
          impratio="1" iterations="50" tolerance="1e-8"/>
  <visual>
    <global offwidth="1280" offheight="720"/>
    <!-- No shadows and no multisampling: on a software renderer (Mesa llvmpipe) these two give
         ~25 fps at 640x480 instead of ~10 (docs/DESIGN.md 6; measured by the render option of hrl-mujoco bench). -->
    <quality shadowsize="0" offsamples="0"/>
    <!-- Soft, shadowless light: shadows halve the software-rendering frame rate (docs/DESIGN.md 6). -->
    <headlight ambient="0.45 0.45 0.45" diffuse="0.35 0.35 0.35" specular="0 0 0"/>
  </visual>
  <asset>
    <texture name="asphalt" type="2d" builtin="flat" rgb1="0.25 0.25 0.27" width="64" height="64"/>
    <material name="asphalt" texture="asphalt" texrepeat="1 1" specular="0" shininess="0"/>
    <material name="marking" rgba="0.95 0.95 0.95 1"/>
    <!-- Dashed lane divider as one textured geom (a geom per dash cost ~10% of the step time):
         a checker texture whose cells alternate white paint and asphalt along the road. -->
    <texture name="dashes" type="2d" builtin="checker" rgb1="0.95 0.95 0.95"
             rgb2="0.25 0.25 0.27" width="64" height="64"/>

    <material name="grass" rgba="0.25 0.45 0.2 1" specular="0" shininess="0"/>
  </asset>
  <worldbody>
    <light name="sun" pos="0 0 50" dir="0.3 0.2 -1" directional="true" castshadow="false"
           diffuse="0.5 0.5 0.5" specular="0.1 0.1 0.1"/>
    <!-- Ground plane: friction 1.0 (dry asphalt). The tyres touch it through explicit contact
         pairs (mjcf_scenes/builder.py), whose own friction is the tyre-road coefficient. -->
    <geom name="ground" type="plane" size="200 20 0.1" material="grass" contype="1"
          conaffinity="1" condim="3" friction="1.0 0.005 0.0001"/>
  </worldbody>
</mujoco>
