<!-- The biped on a floor with a light: the lesson's scene (course_lib.envs.biped).
     View it with: python -m mujoco.viewer --mjcf=models/biped/scene.xml -->
<mujoco model="biped_scene">
  <include file="biped.xml"/>

  <statistic center="0 0 0.12" extent="0.5"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <rgba haze="0.15 0.25 0.35 1"/>
    <global azimuth="120" elevation="-20" offwidth="1280" offheight="720"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0" width="512" height="3072"/>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4" rgb2="0.1 0.2 0.3"
             markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="10 10" reflectance="0.2"/>
  </asset>

  <worldbody>
    <light pos="0 0 3" dir="0 0 -1" directional="true"/>
    <!-- Collides with the torso and the feet (their conaffinity 1); friction 1.0 and contact time constant 0.01 s as theirs. -->
    <geom name="floor" size="0 0 0.05" type="plane" material="groundplane" contype="1" conaffinity="0" friction="1.0 0.005 0.0001" solref="0.01 1"/>
  </worldbody>
</mujoco>
