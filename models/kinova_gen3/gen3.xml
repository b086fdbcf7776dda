<!--
  Kinova Gen3 7-DoF arm (with the vision-module bracelet), MJCF.

  Kinematic chain, joint limits and link inertials: robosuite 1.5.2,
  robosuite/models/assets/robots/kinova3/robot.xml (MIT licence, see LICENSE), which in turn
  comes from Kinova's Gen3 description. Meshes: robosuite's kinova3/meshes/*.stl, decimated
  (see README.md). Changes against robosuite: joints renamed Actuator1..7 -> joint_1..joint_7,
  bodies named after the links, only visual mesh geoms (no collision geoms), default
  damping/armature per actuator size, an `end_effector` site at the tool flange, and no
  actuators (scenes that use the arm add their own).

  Zero configuration: the arm points straight up ("candle"); joints 2, 4 and 6 then have
  their axes along +y, joints 1, 3, 5 and 7 along -z.
-->
<mujoco model="kinova_gen3">
  <compiler angle="radian" meshdir="assets"/>

  <default>
    <default class="gen3">
      <!-- Visual-only meshes: the arm collides with nothing. -->
      <geom type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75294 0.75294 0.75294 1"/>
      <site size="0.005" rgba="1 0.3 0.3 1" group="4"/>
      <!-- Joints 1-4: large Kinova actuators; joints 5-7: small ones. Damping as in robosuite
           (0.1 / 0.01 N m s/rad); armature approximates the reflected rotor inertia of the
           100:1 harmonic drives. -->
      <default class="large_joint">
        <joint damping="0.1" armature="0.1"/>
      </default>
      <default class="small_joint">
        <joint damping="0.01" armature="0.01"/>
      </default>
    </default>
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
  </asset>

  <worldbody>
    <body name="base_link" childclass="gen3">
      <geom mesh="base_link"/>
      <body name="shoulder_link" pos="0 0 0.15643" quat="-3.67321e-06 1 0 0">
        <inertial pos="-2.3e-05 -0.010364 -0.07336" quat="0.707051 0.0451246 -0.0453544 0.704263" mass="1.3773"
                  diaginertia="0.00488868 0.00457 0.00135132"/>
        <joint name="joint_1" class="large_joint" axis="0 0 1"/>
        <geom mesh="shoulder_link"/>
        <body name="half_arm_1_link" pos="0 0.005375 -0.12838" quat="0.707105 0.707108 0 0">
          <inertial pos="-4.4e-05 -0.09958 -0.013278" quat="0.482348 0.516286 -0.516862 0.483366" mass="1.1636"
                    diaginertia="0.0113017 0.011088 0.00102532"/>
          <joint name="joint_2" class="large_joint" axis="0 0 1" range="-2.41 2.41"/>
          <geom mesh="half_arm_1_link"/>
          <body name="half_arm_2_link" pos="0 -0.21038 -0.006375" quat="0.707105 -0.707108 0 0">
            <inertial pos="-4.4e-05 -0.006641 -0.117892" quat="0.706144 0.0213722 -0.0209128 0.707437" mass="1.1636"
                      diaginertia="0.0111633 0.010932 0.00100671"/>
            <joint name="joint_3" class="large_joint" axis="0 0 1"/>
            <geom mesh="half_arm_2_link"/>
            <body name="forearm_link" pos="0 0.006375 -0.21038" quat="0.707105 0.707108 0 0">
              <inertial pos="-1.8e-05 -0.075478 -0.015006" quat="0.483678 0.515961 -0.515859 0.483455" mass="0.9302"
                        diaginertia="0.00834839 0.008147 0.000598606"/>
              <joint name="joint_4" class="large_joint" axis="0 0 1" range="-2.66 2.66"/>
              <geom mesh="forearm_link"/>
              <body name="spherical_wrist_1_link" pos="0 -0.20843 -0.006375" quat="0.707105 -0.707108 0 0">
                <inertial pos="1e-06 -0.009432 -0.063883" quat="0.703558 0.0707492 -0.0707492 0.703558" mass="0.6781"
                          diaginertia="0.00165901 0.001596 0.000346988"/>
                <joint name="joint_5" class="small_joint" axis="0 0 1"/>
                <geom mesh="spherical_wrist_1_link"/>
                <body name="spherical_wrist_2_link" pos="0 0.00017505 -0.10593" quat="0.707105 0.707108 0 0">
                  <inertial pos="1e-06 -0.045483 -0.00965" quat="0.44426 0.550121 -0.550121 0.44426" mass="0.6781"
                            diaginertia="0.00170087 0.001641 0.00035013"/>
                  <joint name="joint_6" class="small_joint" axis="0 0 1" range="-2.23 2.23"/>
                  <geom mesh="spherical_wrist_2_link"/>
                  <body name="bracelet_link" pos="0 -0.10593 -0.00017505" quat="0.707105 -0.707108 0 0">
                    <inertial pos="-0.000281 -0.011402 -0.029798" quat="0.601961 0.40663 -0.381169 0.571843" mass="0.5006"
                              diaginertia="0.000657515 0.000586793 0.000320693"/>
                    <joint name="joint_7" class="small_joint" axis="0 0 1"/>
                    <geom mesh="bracelet_with_vision_link"/>
                    <!-- Tool flange (Kinova's end_effector_link): z points out of the flange,
                         along the joint_7 axis. -->
                    <site name="end_effector" pos="0 0 -0.0615" quat="0 1 0 0"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
