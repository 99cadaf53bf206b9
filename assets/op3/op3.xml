<!--
  Robotis OP3 (20 DoF), mesh-free.
  Kinematic tree, inertials, joints and actuators: mujoco_menagerie robotis_op3/op3.xml (Apache-2.0).
  Geometry: our own primitives (massless; inertia comes only from the <inertial> elements). See NOTES.md.
-->
<mujoco model="op3">
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>
  <option timestep="0.005"/>

  <default>
    <joint damping="1.084" armature="0.045" frictionloss="0.03"/>
    <position kp="21.1" ctrlrange="-3.141592 3.141592" forcerange="-5 5"/>
    <!-- robot geoms touch only the floor: contype 0 / conaffinity 1 never pair with each other -->
    <geom contype="0" conaffinity="1" solref=".004 1" density="0" rgba="0.25 0.25 0.25 1"/>
    <site group="5" type="sphere" size="0.008"/>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="2"/>
    </default>
    <default class="foot">
      <geom type="box" rgba="0.15 0.15 0.15 1"/>
    </default>
  </default>

  <worldbody>
    <light pos="0 0 1.5" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" contype="1" conaffinity="0" rgba="0.3 0.4 0.5 1"/>
    <body name="body_link" pos="0 0 0.27231">
      <inertial pos="-0.01501 0.00013 0.06582" quat="0.704708 0.704003 0.0667707 -0.0575246" mass="1.34928"
        diaginertia="0.00341264 0.00316574 0.00296931"/>
      <freejoint name="root"/>
      <geom name="torso" type="box" pos="-0.015 0 0.065" size="0.05 0.055 0.07"/>
      <site name="torso"/>
      <body name="head_pan_link" pos="-0.001 0 0.1365">
        <inertial pos="0.00233 0 0.00823" quat="0.663575 0.663575 0.244272 -0.244272" mass="0.01176"
          diaginertia="4.23401e-06 3.60599e-06 1.65e-06"/>
        <joint name="head_pan" axis="0 0 1"/>
        <geom class="visual" type="box" pos="0.003 0 0.012" size="0.012 0.014 0.014"/>
        <body name="head_tilt_link" pos="0.01 0.019 0.0285">
          <inertial pos="0.0023 -0.01863 0.0277" quat="0.997312 0.00973825 0.0726131 -0.00102702" mass="0.13631"
            diaginertia="0.000107452 8.72266e-05 4.39413e-05"/>
          <joint name="head_tilt" axis="0 -1 0"/>
          <geom name="head" type="sphere" pos="0.003 -0.019 0.03" size="0.04"/>
          <site name="head" pos="0.003 -0.019 0.03"/>
          <camera name="egocentric" pos="0.01425 -0.019 0.04975" fovy="43.3" mode="fixed"
            euler="0.0 -1.570796 -1.570796"/>
        </body>
      </body>
      <body name="l_sho_pitch_link" pos="-0.001 0.06 0.111">
        <inertial pos="0 0.00823 -0.00233" quat="0.244272 0.663575 0.244272 0.663575" mass="0.01176"
          diaginertia="4.23401e-06 3.60599e-06 1.65e-06"/>
        <joint name="l_sho_pitch" axis="0 1 0"/>
        <geom class="visual" type="box" pos="0.008 0.012 -0.004" size="0.014 0.012 0.014"/>
        <body name="l_sho_roll_link" pos="0.019 0.0285 -0.01">
          <inertial pos="-0.01844 0.04514 0.00028" quat="0.501853 0.50038 -0.498173 0.499588" mass="0.17758"
            diaginertia="0.000234742 0.00022804 3.04183e-05"/>
          <joint name="l_sho_roll" axis="-1 0 0"/>
          <geom name="l_upper_arm" type="capsule" fromto="-0.018 0.012 0 -0.018 0.082 0" size="0.02"/>
          <body name="l_el_link" pos="0 0.0904 -0.0001">
            <inertial pos="-0.019 0.07033 0.0038" quat="0.483289 0.51617 -0.51617 0.483289" mass="0.04127"
              diaginertia="6.8785e-05 6.196e-05 1.2065e-05"/>
            <joint name="l_el" axis="1 0 0"/>
            <geom name="l_forearm" type="capsule" fromto="-0.019 0.012 0.004 -0.006 0.134 0" size="0.016"/>
            <site name="left_hand" pos="0 0.15 0"/>
          </body>
        </body>
      </body>
      <body name="r_sho_pitch_link" pos="-0.001 -0.06 0.111">
        <inertial pos="0 -0.00823 -0.00233" quat="-0.244272 0.663575 -0.244272 0.663575" mass="0.01176"
          diaginertia="4.23401e-06 3.60599e-06 1.65e-06"/>
        <joint name="r_sho_pitch" axis="0 -1 0"/>
        <geom class="visual" type="box" pos="0.008 -0.012 -0.004" size="0.014 0.012 0.014"/>
        <body name="r_sho_roll_link" pos="0.019 -0.0285 -0.01">
          <inertial pos="-0.01844 -0.04514 0.00028" quat="0.50038 0.501853 -0.499588 0.498173" mass="0.17758"
            diaginertia="0.000234742 0.00022804 3.04183e-05"/>
          <joint name="r_sho_roll" axis="-1 0 0"/>
          <geom name="r_upper_arm" type="capsule" fromto="-0.018 -0.012 0 -0.018 -0.082 0" size="0.02"/>
          <body name="r_el_link" pos="0 -0.0904 -0.0001">
            <inertial pos="-0.019 -0.07033 0.0038" quat="0.51617 0.483289 -0.483289 0.51617" mass="0.04127"
              diaginertia="6.8785e-05 6.196e-05 1.2065e-05"/>
            <joint name="r_el" axis="1 0 0"/>
            <geom name="r_forearm" type="capsule" fromto="-0.019 -0.012 0.004 -0.006 -0.134 0" size="0.016"/>
            <site name="right_hand" pos="0 -0.15 0"/>
          </body>
        </body>
      </body>
      <body name="l_hip_yaw_link" pos="0 0.035 0">
        <inertial pos="-0.00157 0 -0.00774" quat="0.499041 0.500957 0.500957 0.499041" mass="0.01181"
          diaginertia="4.3e-06 4.12004e-06 1.50996e-06"/>
        <joint name="l_hip_yaw" axis="0 0 -1"/>
        <geom class="visual" type="box" pos="-0.002 0 -0.008" size="0.014 0.014 0.008"/>
        <body name="l_hip_roll_link" pos="-0.024 0 -0.0285">
          <inertial pos="0.00388 0.00028 -0.01214" quat="0.502657 0.490852 0.498494 0.507842" mass="0.17886"
            diaginertia="0.000125243 0.000108598 4.65693e-05"/>
          <joint name="l_hip_roll" axis="-1 0 0"/>
          <geom name="l_hip" type="box" pos="0.004 0 -0.012" size="0.034 0.018 0.02"/>
          <body name="l_hip_pitch_link" pos="0.0241 0.019 0">
            <inertial pos="0.00059 -0.01901 -0.08408" quat="0.999682 0.0246915 0.00447825 -0.002482" mass="0.11543"
              diaginertia="0.000104996 9.63044e-05 2.47492e-05"/>
            <joint name="l_hip_pitch" axis="0 1 0"/>
            <geom name="l_thigh" type="capsule" fromto="0 -0.019 -0.02 0 -0.019 -0.1" size="0.02"/>
            <body name="l_knee_link" pos="0 0 -0.11015">
              <inertial pos="0 -0.02151 -0.055" mass="0.04015" diaginertia="3.715e-05 2.751e-05 1.511e-05"/>
              <joint name="l_knee" axis="0 1 0"/>
              <geom name="l_shin" type="capsule" fromto="0 -0.019 0 0 -0.019 -0.09" size="0.02"/>
              <body name="l_ank_pitch_link" pos="0 0 -0.11">
                <inertial pos="-0.02022 -0.01872 0.01214" quat="0.490852 0.502657 0.507842 0.498494" mass="0.17886"
                  diaginertia="0.000125243 0.000108598 4.65693e-05"/>
                <joint name="l_ank_pitch" axis="0 -1 0"/>
                <geom name="l_ankle" type="box" pos="-0.02 -0.019 0.012" size="0.034 0.018 0.02"/>
                <body name="l_ank_roll_link" pos="-0.0241 -0.019 0">
                  <inertial pos="0.02373 0.01037 -0.0276" quat="0.0078515 0.707601 0.0113965 0.706477" mass="0.06934"
                    diaginertia="0.000115818 7.87135e-05 4.03389e-05"/>
                  <joint name="l_ank_roll" axis="1 0 0"/>
                  <!-- the two sole boxes are the source's own foot geoms; sole plane at z = -0.0305 -->
                  <geom name="l_foot1" class="foot" pos="0.024 0.013 -0.0265" size="0.0635 0.028 0.004"/>
                  <geom name="l_foot2" class="foot" pos="0.024 0.0125 -0.0265" size="0.057 0.039 0.004"/>
                  <geom class="visual" type="box" pos="0.008 0.01 -0.012" size="0.03 0.02 0.014"/>
                  <site name="left_foot" pos="0.024 0.0125 -0.0305"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="r_hip_yaw_link" pos="0 -0.035 0">
        <inertial pos="-0.00157 0 -0.00774" quat="0.499041 0.500957 0.500957 0.499041" mass="0.01181"
          diaginertia="4.3e-06 4.12004e-06 1.50996e-06"/>
        <joint name="r_hip_yaw" axis="0 0 -1"/>
        <geom class="visual" type="box" pos="-0.002 0 -0.008" size="0.014 0.014 0.008"/>
        <body name="r_hip_roll_link" pos="-0.024 0 -0.0285">
          <inertial pos="0.00388 -0.00028 -0.01214" quat="0.507842 0.498494 0.490852 0.502657" mass="0.17886"
            diaginertia="0.000125243 0.000108598 4.65693e-05"/>
          <joint name="r_hip_roll" axis="-1 0 0"/>
          <geom name="r_hip" type="box" pos="0.004 0 -0.012" size="0.034 0.018 0.02"/>
          <body name="r_hip_pitch_link" pos="0.0241 -0.019 0">
            <inertial pos="0.00059 0.01901 -0.08408" quat="0.999682 -0.0246915 0.00447825 0.002482" mass="0.11543"
              diaginertia="0.000104996 9.63044e-05 2.47492e-05"/>
            <joint name="r_hip_pitch" axis="0 -1 0"/>
            <geom name="r_thigh" type="capsule" fromto="0 0.019 -0.02 0 0.019 -0.1" size="0.02"/>
            <body name="r_knee_link" pos="0 0 -0.11015">
              <inertial pos="0 0.02151 -0.055" mass="0.04015" diaginertia="3.715e-05 2.751e-05 1.511e-05"/>
              <joint name="r_knee" axis="0 -1 0"/>
              <geom name="r_shin" type="capsule" fromto="0 0.019 0 0 0.019 -0.09" size="0.02"/>
              <body name="r_ank_pitch_link" pos="0 0 -0.11">
                <inertial pos="-0.02022 0.01872 0.01214" quat="0.498494 0.507842 0.502657 0.490852" mass="0.17886"
                  diaginertia="0.000125243 0.000108598 4.65693e-05"/>
                <joint name="r_ank_pitch" axis="0 1 0"/>
                <geom name="r_ankle" type="box" pos="-0.02 0.019 0.012" size="0.034 0.018 0.02"/>
                <body name="r_ank_roll_link" pos="-0.0241 0.019 0">
                  <inertial pos="0.02373 -0.01037 -0.0276" quat="-0.0078515 0.707601 -0.0113965 0.706477" mass="0.06934"
                    diaginertia="0.000115818 7.87135e-05 4.03389e-05"/>
                  <joint name="r_ank_roll" axis="1 0 0"/>
                  <geom name="r_foot1" class="foot" pos="0.024 -0.013 -0.0265" size="0.0635 0.028 0.004"/>
                  <geom name="r_foot2" class="foot" pos="0.024 -0.0125 -0.0265" size="0.057 0.039 0.004"/>
                  <geom class="visual" type="box" pos="0.008 -0.01 -0.012" size="0.03 0.02 0.014"/>
                  <site name="right_foot" pos="0.024 -0.0125 -0.0305"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <exclude body1="l_hip_yaw_link" body2="l_hip_pitch_link"/>
    <exclude body1="r_hip_yaw_link" body2="r_hip_pitch_link"/>
  </contact>

  <actuator>
    <position name="head_pan_act" joint="head_pan"/>
    <position name="head_tilt_act" joint="head_tilt"/>
    <position name="l_sho_pitch_act" joint="l_sho_pitch"/>
    <position name="l_sho_roll_act" joint="l_sho_roll"/>
    <position name="l_el_act" joint="l_el"/>
    <position name="r_sho_pitch_act" joint="r_sho_pitch"/>
    <position name="r_sho_roll_act" joint="r_sho_roll"/>
    <position name="r_el_act" joint="r_el"/>
    <position name="l_hip_yaw_act" joint="l_hip_yaw"/>
    <position name="l_hip_roll_act" joint="l_hip_roll"/>
    <position name="l_hip_pitch_act" joint="l_hip_pitch"/>
    <position name="l_knee_act" joint="l_knee"/>
    <position name="l_ank_pitch_act" joint="l_ank_pitch"/>
    <position name="l_ank_roll_act" joint="l_ank_roll"/>
    <position name="r_hip_yaw_act" joint="r_hip_yaw"/>
    <position name="r_hip_roll_act" joint="r_hip_roll"/>
    <position name="r_hip_pitch_act" joint="r_hip_pitch"/>
    <position name="r_knee_act" joint="r_knee"/>
    <position name="r_ank_pitch_act" joint="r_ank_pitch"/>
    <position name="r_ank_roll_act" joint="r_ank_roll"/>
  </actuator>

  <keyframe>
    <!-- slight knee bend (hip -/+0.25, knee +/-0.5, ankle +/-0.25), arms 45 deg down, feet flat on the floor -->
    <key name="stand"
      qpos="0 0 0.27231 1 0 0 0
            0 0  0 0.785 -0.785  0 -0.785 0.785
            0 0 -0.25 0.5 0.25 0  0 0 0.25 -0.5 -0.25 0"
      ctrl="0 0  0 0.785 -0.785  0 -0.785 0.785
            0 0 -0.25 0.5 0.25 0  0 0 0.25 -0.5 -0.25 0"/>
  </keyframe>
</mujoco>
