<!--
  Planar-legged quadruped for lesson 2 (walking with DDPG), MJCF. Our own model (MIT, see LICENSE),
  after the facts published for MATLAB's "Quadruped Robot Locomotion Using DDPG Agent" example,
  scaled down to 0.35 m leg segments; see README.md for the numbers and why.

  Frames: x forward, y to the left, z up. Each leg has a hip and a knee revolute joint, both
  pitching about +y. 0 rad = straight leg pointing vertically down; a positive angle swings the
  part below the joint backwards (towards -x). In the keyframe `stand` (hip -0.8234, knee 1.6468
  = 2 x 0.8234 rad) the thighs lean forward, the knees point forward and each foot is directly
  under its hip; the torso centre is then 2 L cos(0.8234) + r_foot = 0.50081 m above the floor.

  Collisions: only the torso box and the four foot spheres collide, and only with the floor
  (robot geoms: contype 0, conaffinity 1; the floor in scene.xml: contype 1); thighs and shanks
  are visual and inertial only.
-->
<mujoco model="quadruped">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.005" integrator="implicitfast" cone="elliptic"/>

  <default>
    <default class="quadruped">
      <geom contype="0" conaffinity="0" condim="3" friction="1.0 0.005 0.0001" rgba="0.25 0.3 0.35 1"/>
      <joint type="hinge" axis="0 1 0" damping="0.5" armature="0.01"/>
      <site size="0.015" rgba="1 0.3 0.3 1" group="4"/>
      <motor gear="1" ctrlrange="-10 10"/>
      <default class="hip">
        <joint range="-1.5708 1.5708"/>
      </default>
      <default class="knee">
        <joint range="0 2.6"/>
      </default>
      <default class="thigh">
        <geom type="capsule" size="0.025" fromto="0 0 0 0 0 -0.35" mass="0.3" rgba="0.85 0.45 0.1 1"/>
      </default>
      <default class="shank">
        <geom type="capsule" size="0.02" fromto="0 0 0 0 0 -0.35" mass="0.15" rgba="0.85 0.45 0.1 1"/>
      </default>
      <default class="foot">
        <geom type="sphere" size="0.025" pos="0 0 -0.35" mass="0.05" conaffinity="1" rgba="0.1 0.1 0.1 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="torso" pos="0 0 0.50081196" childclass="quadruped">
      <freejoint name="root"/>
      <camera name="track" mode="trackcom" pos="0.4 -2.2 0.35" xyaxes="1 0 0 0 0.15 1"/>
      <geom name="torso" type="box" size="0.3 0.225 0.05" mass="6" conaffinity="1" rgba="0.3 0.45 0.65 1"/>
      <site name="head" pos="0.3 0 0"/>
      <site name="tail" pos="-0.3 0 0"/>

      <body name="front_left_thigh" pos="0.25 0.25 0">
        <joint name="front_left_hip" class="hip"/>
        <geom name="front_left_thigh" class="thigh"/>
        <body name="front_left_shank" pos="0 0 -0.35">
          <joint name="front_left_knee" class="knee"/>
          <site name="front_left_knee_site"/>
          <geom name="front_left_shank" class="shank"/>
          <geom name="front_left_foot" class="foot"/>
        </body>
      </body>

      <body name="front_right_thigh" pos="0.25 -0.25 0">
        <joint name="front_right_hip" class="hip"/>
        <geom name="front_right_thigh" class="thigh"/>
        <body name="front_right_shank" pos="0 0 -0.35">
          <joint name="front_right_knee" class="knee"/>
          <site name="front_right_knee_site"/>
          <geom name="front_right_shank" class="shank"/>
          <geom name="front_right_foot" class="foot"/>
        </body>
      </body>

      <body name="rear_left_thigh" pos="-0.25 0.25 0">
        <joint name="rear_left_hip" class="hip"/>
        <geom name="rear_left_thigh" class="thigh"/>
        <body name="rear_left_shank" pos="0 0 -0.35">
          <joint name="rear_left_knee" class="knee"/>
          <site name="rear_left_knee_site"/>
          <geom name="rear_left_shank" class="shank"/>
          <geom name="rear_left_foot" class="foot"/>
        </body>
      </body>

      <body name="rear_right_thigh" pos="-0.25 -0.25 0">
        <joint name="rear_right_hip" class="hip"/>
        <geom name="rear_right_thigh" class="thigh"/>
        <body name="rear_right_shank" pos="0 0 -0.35">
          <joint name="rear_right_knee" class="knee"/>
          <site name="rear_right_knee_site"/>
          <geom name="rear_right_shank" class="shank"/>
          <geom name="rear_right_foot" class="foot"/>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor class="quadruped" name="front_left_hip" joint="front_left_hip"/>
    <motor class="quadruped" name="front_left_knee" joint="front_left_knee"/>
    <motor class="quadruped" name="front_right_hip" joint="front_right_hip"/>
    <motor class="quadruped" name="front_right_knee" joint="front_right_knee"/>
    <motor class="quadruped" name="rear_left_hip" joint="rear_left_hip"/>
    <motor class="quadruped" name="rear_left_knee" joint="rear_left_knee"/>
    <motor class="quadruped" name="rear_right_hip" joint="rear_right_hip"/>
    <motor class="quadruped" name="rear_right_knee" joint="rear_right_knee"/>
  </actuator>

  <keyframe>
    <!-- Feet just touching the floor: torso centre at 2 x 0.35 x cos(0.8234) + 0.025 m. -->
    <key name="stand"
         qpos="0 0 0.50081196 1 0 0 0  -0.8234 1.6468  -0.8234 1.6468  -0.8234 1.6468  -0.8234 1.6468"/>
  </keyframe>
</mujoco>
