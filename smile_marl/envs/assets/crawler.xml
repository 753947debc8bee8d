<!-- A planar four-joint crawler, written for smile_marl's docs ("Your own robot"): a torso on
     a planar root (rootx, rootz, rooty, unactuated: the global state) and two legs of two hinges
     each (hip, knee), one motor per hinge: four agents. -->
<mujoco model="crawler">
  <compiler angle="degree" inertiafromgeom="true"/>
  <option timestep="0.01" integrator="RK4"/>
  <default>
    <joint armature="0.1" damping="0.5" limited="true" solimplimit="0 .8 .03" solreflimit=".02 1"/>
    <geom conaffinity="0" condim="3" contype="1" friction="0.8 0.1 0.1" rgba="0.7 0.5 0.3 1"/>
    <motor ctrllimited="true" ctrlrange="-1 1"/>
  </default>
  <asset>
    <texture builtin="checker" height="100" name="grid" rgb1="0.2 0.3 0.4" rgb2="0.1 0.2 0.3"
      type="2d" width="100"/>
    <material name="grid" texrepeat="40 40" texture="grid"/>
  </asset>
  <worldbody>
    <light directional="true" diffuse="0.8 0.8 0.8" pos="0 0 3" dir="0 0 -1"/>
    <geom conaffinity="1" condim="3" material="grid" name="floor" pos="0 0 0" size="40 40 0.1"
      type="plane"/>
    <body name="torso" pos="0 0 0.45">
      <camera name="track" mode="trackcom" pos="0 -3 0.3" xyaxes="1 0 0 0 0 1"/>
      <joint armature="0" damping="0" limited="false" name="rootx" type="slide" axis="1 0 0"/>
      <joint armature="0" damping="0" limited="false" name="rootz" type="slide" axis="0 0 1"/>
      <joint armature="0" damping="0" limited="false" name="rooty" type="hinge" axis="0 1 0"/>
      <geom fromto="-0.4 0 0 0.4 0 0" name="torso" size="0.06" type="capsule"/>
      <body name="back_thigh" pos="-0.4 0 0">
        <joint axis="0 1 0" name="back_hip" range="-50 50"/>
        <geom fromto="0 0 0 0 0 -0.22" name="back_thigh" size="0.04" type="capsule"/>
        <body name="back_shin" pos="0 0 -0.22">
          <joint axis="0 1 0" name="back_knee" range="-70 10"/>
          <geom fromto="0 0 0 0.05 0 -0.2" name="back_shin" size="0.035" type="capsule"/>
        </body>
      </body>
      <body name="front_thigh" pos="0.4 0 0">
        <joint axis="0 1 0" name="front_hip" range="-50 50"/>
        <geom fromto="0 0 0 0 0 -0.22" name="front_thigh" size="0.04" type="capsule"/>
        <body name="front_shin" pos="0 0 -0.22">
          <joint axis="0 1 0" name="front_knee" range="-10 70"/>
          <geom fromto="0 0 0 -0.05 0 -0.2" name="front_shin" size="0.035" type="capsule"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor gear="60" joint="back_hip" name="back_hip"/>
    <motor gear="40" joint="back_knee" name="back_knee"/>
    <motor gear="60" joint="front_hip" name="front_hip"/>
    <motor gear="40" joint="front_knee" name="front_knee"/>
  </actuator>
</mujoco>
