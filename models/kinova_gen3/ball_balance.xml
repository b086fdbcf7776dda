<!--
  Ball balancing on a plate held by a Kinova Gen3 arm (re-creation of MATLAB's Kinova
  ball-balance example).

  The arm is gen3.xml's chain (same link frames, inertials and meshes) with joints 1-5 removed:
  each of those links is placed at the pose its joint would give at the fixed angle below,
  written as a <frame> with robosuite's link offset holding a body rotated about its own z
  (the joint axis) by that angle. Only joint_6 (wrist pitch) and joint_7 (flange roll) move,
  each driven by a torque motor.

  Fixed angles (why):
    joint_1 =   0 deg   the arm reaches along world +x.
    joint_2 =  45 deg   upper arm leans 45 deg forward (towards +x).
    joint_3 = 180 deg   turns the forearm so that joints 4 and 6 bend the arm forwards (their
                        axes become world -y); it also puts the flange axis in the plane y ~ 0.
    joint_4 =  20 deg   forearm leans 45 - 20 = 25 deg from vertical.
    joint_5 =   0 deg
  Then joint_6 = -65 deg bends the wrist a further 65 deg forwards: 25 + 65 = 90 deg, so the
  flange (joint_7) axis is horizontal, along world x, and joint_6's axis is horizontal along
  world -y, 0.167 m behind the flange and about 0.30 m behind the plate centre. At
  joint_7 = -90 deg the bracelet's y axis points straight up (its centre of mass, which sits
  0.011 m off the axis along -y, hangs below the axis, so joint_7 needs almost no holding
  torque), and the plate is mounted with its normal along that axis: at the nominal pose
  (joint_6 = -65 deg, joint_7 = -90 deg) the plate is level, its frame is aligned with the
  world frame, its mid-plane contains the flange axis, joint_7 rolls it (about x) and joint_6
  pitches it (about y) and carries its weight. See README.md for the resulting numbers.
-->
<mujoco model="kinova_gen3_ball_balance">
  <compiler angle="radian" meshdir="assets"/>

  <!-- 1 ms physics step (the agent acts every 10 steps = 0.01 s); elliptic friction cones for
       the ball's 6-D (sliding, torsional, rolling) contacts. Semi-implicit Euler: with
       implicitfast a ball heavier than the nominal one could spin up on a nearly still plate and
       be thrown off it, or blow the simulation up (models/kinova_gen3/README.md, "Other balls");
       the arm's joint damping is small, so an implicit integrator buys nothing here. -->
  <option timestep="0.001" integrator="Euler" cone="elliptic"/>

  <statistic center="0.6 0 0.6" extent="1.0"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <rgba haze="0.15 0.25 0.35 1"/>
    <global azimuth="150" elevation="-25"/>
  </visual>

  <default>
    <default class="gen3">
      <geom type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75294 0.75294 0.75294 1"/>
      <site size="0.005" rgba="1 0.3 0.3 1" group="4"/>
      <joint damping="0.01" armature="0.01"/>
    </default>
    <!-- Every geom is contact-free by default; the only contacts are the explicit <pair>s
         below (ball-plate, ball-floor). -->
    <geom contype="0" conaffinity="0"/>
    <!-- motor torque limit: +/- 5 N m, about 3x the 1.57 N m that joint_6 needs to hold the
         plate level (the Gen3's small actuators are rated for 13 N m). -->
    <motor ctrlrange="-5 5" gear="1"/>
  </default>

  <asset>
    <mesh name="base_link" file="base_link.stl"/>
    <mesh name="shoulder_link" file="shoulder_link.stl"/>
    <mesh name="half_arm_1_link" file="half_arm_1_link.stl"/>
    <mesh name="half_arm_2_link" file="half_arm_2_link.stl"/>
    <mesh name="forearm_link" file="forearm_link.stl"/>
    <mesh name="spherical_wrist_1_link" file="spherical_wrist_1_link.stl"/>
    <mesh name="spherical_wrist_2_link" file="spherical_wrist_2_link.stl"/>
    <mesh name="bracelet_with_vision_link" file="bracelet_with_vision_link.stl"/>
    <texture type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0" width="512" height="3072"/>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4" rgb2="0.1 0.2 0.3"
             markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="5 5" reflectance="0.2"/>
  </asset>

  <worldbody>
    <!-- slightly oblique: a light straight down gives shadow acne on the level plate -->
    <light pos="0.6 -0.3 2.0" dir="0 0.15 -1" directional="true"/>
    <geom name="floor" size="0 0 0.05" type="plane" material="groundplane"/>

    <!-- Arm base on the floor. -->
    <body name="base_link" childclass="gen3">
      <geom mesh="base_link"/>
      <!-- joint_1 fixed at 0 deg -->
      <frame pos="0 0 0.15643" quat="-3.67321e-06 1 0 0">
        <body name="shoulder_link" euler="0 0 0">
          <inertial pos="-2.3e-05 -0.010364 -0.07336" quat="0.707051 0.0451246 -0.0453544 0.704263" mass="1.3773"
                    diaginertia="0.00488868 0.00457 0.00135132"/>
          <geom mesh="shoulder_link"/>
          <!-- joint_2 fixed at 45 deg = 0.785398 rad -->
          <frame pos="0 0.005375 -0.12838" quat="0.707105 0.707108 0 0">
            <body name="half_arm_1_link" euler="0 0 0.785398">
              <inertial pos="-4.4e-05 -0.09958 -0.013278" quat="0.482348 0.516286 -0.516862 0.483366" mass="1.1636"
                        diaginertia="0.0113017 0.011088 0.00102532"/>
              <geom mesh="half_arm_1_link"/>
              <!-- joint_3 fixed at 180 deg = 3.141593 rad -->
              <frame pos="0 -0.21038 -0.006375" quat="0.707105 -0.707108 0 0">
                <body name="half_arm_2_link" euler="0 0 3.141593">
                  <inertial pos="-4.4e-05 -0.006641 -0.117892" quat="0.706144 0.0213722 -0.0209128 0.707437" mass="1.1636"
                            diaginertia="0.0111633 0.010932 0.00100671"/>
                  <geom mesh="half_arm_2_link"/>
                  <!-- joint_4 fixed at 20 deg = 0.349066 rad -->
                  <frame pos="0 0.006375 -0.21038" quat="0.707105 0.707108 0 0">
                    <body name="forearm_link" euler="0 0 0.349066">
                      <inertial pos="-1.8e-05 -0.075478 -0.015006" quat="0.483678 0.515961 -0.515859 0.483455" mass="0.9302"
                                diaginertia="0.00834839 0.008147 0.000598606"/>
                      <geom mesh="forearm_link"/>
                      <!-- joint_5 fixed at 0 deg -->
                      <frame pos="0 -0.20843 -0.006375" quat="0.707105 -0.707108 0 0">
                        <body name="spherical_wrist_1_link" euler="0 0 0">
                          <inertial pos="1e-06 -0.009432 -0.063883" quat="0.703558 0.0707492 -0.0707492 0.703558" mass="0.6781"
                                    diaginertia="0.00165901 0.001596 0.000346988"/>
                          <geom mesh="spherical_wrist_1_link"/>
                          <body name="spherical_wrist_2_link" pos="0 0.00017505 -0.10593" quat="0.707105 0.707108 0 0">
                            <inertial pos="1e-06 -0.045483 -0.00965" quat="0.44426 0.550121 -0.550121 0.44426" mass="0.6781"
                                      diaginertia="0.00170087 0.001641 0.00035013"/>
                            <!-- wrist pitch: tilts the plate about world y -->
                            <joint name="joint_6" axis="0 0 1" range="-2.23 2.23"/>
                            <geom mesh="spherical_wrist_2_link"/>
                            <body name="bracelet_link" pos="0 -0.10593 -0.00017505" quat="0.707105 -0.707108 0 0">
                              <inertial pos="-0.000281 -0.011402 -0.029798" quat="0.601961 0.40663 -0.381169 0.571843" mass="0.5006"
                                        diaginertia="0.000657515 0.000586793 0.000320693"/>
                              <!-- flange roll: tilts the plate about world x -->
                              <joint name="joint_7" axis="0 0 1"/>
                              <geom mesh="bracelet_with_vision_link"/>
                              <site name="end_effector" pos="0 0 -0.0615" quat="0 1 0 0"/>
                              <!-- Plate, rigidly mounted on the flange. Mount rotation quat="0.5 -0.5 0.5 0.5":
                                   plate x = bracelet -z (out of the flange, along the joint_7 axis),
                                   plate y = bracelet -x, plate z (normal) = bracelet +y.
                                   Its centre is on the flange axis, 0.135 m beyond the flange face
                                   (half the plate, 0.125 m, plus a 0.01 m adapter). -->
                              <body name="plate" pos="0 0 -0.1965" quat="0.5 -0.5 0.5 0.5">
                                <!-- 0.25 x 0.25 x 0.005 m, 0.2 kg, uniform box -->
                                <inertial pos="0 0 0" mass="0.2" diaginertia="0.00104208 0.00104208 0.00208333"/>
                                <geom name="plate" type="box" size="0.125 0.125 0.0025" rgba="0.85 0.85 0.9 1" group="1"/>
                                <!-- adapter between flange face and plate edge (visual only, massless) -->
                                <geom name="plate_adapter" type="cylinder" size="0.03 0.005" pos="-0.13 0 0"
                                      euler="0 1.570796 0" rgba="0.2 0.2 0.2 1" group="1" mass="0"/>
                                <site name="plate_center" pos="0 0 0.0025" size="0.004" rgba="1 0 0 1" group="1"/>
                              </body>
                            </body>
                          </body>
                        </body>
                      </frame>
                    </body>
                  </frame>
                </body>
              </frame>
            </body>
          </frame>
        </body>
      </frame>
    </body>

    <!-- Ping-pong ball: r = 0.02 m, m = 0.0027 kg, hollow shell 0.0002 m thick.
         Thick-shell inertia I = 2/5 m (ro^5 - ri^5) / (ro^3 - ri^3) with ro = 0.02, ri = 0.0198:
         I = 7.12848e-07 kg m^2 (= 0.660 m r^2; thin shell 2/3 m r^2 = 7.2e-07), so on a slope it
         rolls down at g sin(theta) / (1 + 0.660) = 0.602 g sin(theta). -->
    <body name="ball" pos="0.7 0 0.9">
      <freejoint name="ball_free"/>
      <inertial pos="0 0 0" mass="0.0027" diaginertia="7.12848e-07 7.12848e-07 7.12848e-07"/>
      <geom name="ball" type="sphere" size="0.02" rgba="1 0.55 0.1 1" group="1"/>
    </body>
  </worldbody>

  <contact>
    <!-- friction: MuJoCo has one (static = dynamic) sliding coefficient; 0.5 is the ball's static
         coefficient (dynamic is 0.3 in the original), enough for rolling without slipping on
         slopes up to ~50 deg. Torsional 1e-4 m and rolling 2e-5 m (= 1e-3 r) are small, so the
         rolling acceleration stays within ~1 % of 3/5 g sin(theta).
         solref (negative = direct form): stiffness 2e5 1/s^2, damping 30 1/s, a mass-normalised
         spring-damper with natural frequency ~450 rad/s (~7 ms contact, 3 mm deformation at
         1.4 m/s) and damping ratio ~0.034, i.e. restitution ~0.89. Measured rebound height /
         drop height for a 0.1 m drop onto the level plate (arm held): 0.788 (0.89^2 = 0.792);
         0.793 from 0.05 m, 0.789 from 0.2 m. Tuned for the 1 ms step: at 2 ms the ratio
         depends on the drop height (0.88 ... 0.77). -->
    <pair name="ball_plate" geom1="ball" geom2="plate" condim="6" friction="0.5 0.5 1e-4 2e-5 2e-5"
          solref="-200000 -30" solimp="0.95 0.99 0.001"/>
    <pair name="ball_floor" geom1="ball" geom2="floor" condim="6" friction="0.5 0.5 1e-4 2e-5 2e-5"
          solref="-200000 -30" solimp="0.95 0.99 0.001"/>
  </contact>

  <!-- Nominal pose: joint_6 = -65 deg, joint_7 = -90 deg (plate level), ball at rest on the
       plate centre (0.012 mm contact penetration); ctrl = the torques that hold this pose
       against gravity (joint_6 1.570 N m incl. the ball, joint_7 -0.001 N m). -->
  <keyframe>
    <key name="nominal" qpos="-1.134464 -1.570796  0.732806 0.001346 0.889727  1 0 0 0" ctrl="1.5700 -0.0014"/>
  </keyframe>

  <actuator>
    <motor name="wrist_torque" joint="joint_6"/>
    <motor name="hand_torque" joint="joint_7"/>
  </actuator>
</mujoco>
