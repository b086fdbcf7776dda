<!--
  Small biped for lesson 3 (walking with an evolution strategy and TD3), MJCF. Our own model (MIT,
  see LICENSE), after the facts published for MATLAB's "Train Biped Robot to Walk Using Evolution
  Strategy-Reinforcement Learning Agents" example (+/-3 N m joint torques; from its parameter file
  robotParametersRL.m: 10 cm leg segments, 5 x 8 x 8 cm torso, 5 x 4 x 1 cm feet, hip height 18 cm
  at reset); see README.md for the numbers and why the masses differ from the original's.

  Frames: x forward, y to the left, z up. The torso is free in 3-D (freejoint `root`). Each leg
  has a hip, a knee and an ankle revolute joint, all pitching about +y. 0 rad = straight leg
  pointing vertically down with the foot flat; a positive angle swings the part below the joint
  backwards (towards -x). In the keyframe `stand` (hip -0.4510, knee 0.9021, ankle -0.4510 rad:
  the original's reset pose, each ankle 0.18 m straight below its hip, knees forward, feet flat)
  the torso centre is 0.01 + 0.18 + 0.02 = 0.21 m above the floor.

  Collisions: only the torso box and the two foot boxes collide, and only with the floor (robot
  geoms: contype 0, the torso and feet conaffinity 1; the floor in scene.xml: contype 1,
  conaffinity 0); thighs and shanks are visual and inertial only, the feet never touch each other.
-->
<mujoco model="biped">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.005" integrator="implicitfast" cone="elliptic"/>

  <default>
    <default class="biped">
      <geom contype="0" conaffinity="0" condim="3" friction="1.0 0.005 0.0001" solref="0.01 1" rgba="0.25 0.3 0.35 1"/>
      <joint type="hinge" axis="0 1 0" damping="0.2" armature="0.005"/>
      <motor gear="1" ctrlrange="-3 3"/>
      <default class="hip">
        <joint range="-1.5708 1.5708"/>
      </default>
      <default class="knee">
        <joint range="0 2.6"/>
      </default>
      <default class="ankle">
        <joint range="-1.0 1.0"/>
      </default>
      <default class="thigh">
        <geom type="capsule" size="0.0075" fromto="0 0 0 0 0 -0.1" mass="0.12" rgba="0.85 0.45 0.1 1"/>
      </default>
      <default class="shank">
        <geom type="capsule" size="0.0075" fromto="0 0 0 0 0 -0.1" mass="0.08" rgba="0.85 0.45 0.1 1"/>
      </default>
      <default class="foot">
        <!-- top face at the ankle axis, centre 1 cm ahead of it: heel 1.5 cm behind, toe 3.5 cm ahead -->
        <geom type="box" size="0.025 0.02 0.005" pos="0.01 0 -0.005" mass="0.05" conaffinity="1" rgba="0.1 0.1 0.1 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="torso" pos="0 0 0.21" childclass="biped">
      <freejoint name="root"/>
      <camera name="track" mode="trackcom" pos="0 -0.8 0.02" xyaxes="1 0 0 0 0.1 1"/>
      <geom name="torso" type="box" size="0.025 0.04 0.04" mass="1.5" conaffinity="1" rgba="0.3 0.45 0.65 1"/>

      <body name="left_thigh" pos="0 0.03 -0.02">
        <joint name="left_hip" class="hip"/>
        <geom name="left_thigh" class="thigh"/>
        <body name="left_shank" pos="0 0 -0.1">
          <joint name="left_knee" class="knee"/>
          <geom name="left_shank" class="shank"/>
          <body name="left_foot" pos="0 0 -0.1">
            <joint name="left_ankle" class="ankle"/>
            <geom name="left_foot" class="foot"/>
          </body>
        </body>
      </body>

      <body name="right_thigh" pos="0 -0.03 -0.02">
        <joint name="right_hip" class="hip"/>
        <geom name="right_thigh" class="thigh"/>
        <body name="right_shank" pos="0 0 -0.1">
          <joint name="right_knee" class="knee"/>
          <geom name="right_shank" class="shank"/>
          <body name="right_foot" pos="0 0 -0.1">
            <joint name="right_ankle" class="ankle"/>
            <geom name="right_foot" class="foot"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <!-- In the original's order: per leg ankle, knee, hip; left leg first (the env's action order). -->
  <actuator>
    <motor class="biped" name="left_ankle" joint="left_ankle"/>
    <motor class="biped" name="left_knee" joint="left_knee"/>
    <motor class="biped" name="left_hip" joint="left_hip"/>
    <motor class="biped" name="right_ankle" joint="right_ankle"/>
    <motor class="biped" name="right_knee" joint="right_knee"/>
    <motor class="biped" name="right_hip" joint="right_hip"/>
  </actuator>

  <keyframe>
    <!-- Soles on the floor: torso centre at 0.01 (foot) + 0.18 (hip height) + 0.02 (hip below torso centre) m.
         Joint order is the tree's: left hip, knee, ankle, then right hip, knee, ankle. -->
    <key name="stand"
         qpos="0 0 0.21 1 0 0 0  -0.451026811796 0.902053623593 -0.451026811796  -0.451026811796 0.902053623593 -0.451026811796"/>
  </keyframe>
</mujoco>
