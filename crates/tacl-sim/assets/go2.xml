<!--
  Unitree Go2 with primitive collision geometry, written for tacl from the
  numbers of MuJoCo Menagerie's unitree_go2 (../shared/reference/go2-model.md).
  Legs and actuators are in the policy order FR, FL, RR, RL (hip, thigh, calf).
  Torques are computed by tacl's PD loop at every physics step and written to
  the motors; the robot touches only the terrain (contype 0, conaffinity 1).
-->
<mujoco model="go2">
  <compiler angle="radian" autolimits="true"/>
  <size memory="4M"/>
  <option timestep="0.005" integrator="implicitfast" cone="pyramidal" solver="Newton"
          iterations="4" ls_iterations="10"/>
  <default>
    <default class="go2">
      <geom contype="0" conaffinity="1" condim="3" friction="0.6 0.02 0.01"/>
      <joint armature="0.01" damping="0" frictionloss="0"/>
      <default class="hip"><joint axis="1 0 0" range="-1.0472 1.0472"/></default>
      <default class="front_thigh"><joint axis="0 1 0" range="-1.5708 3.4907"/></default>
      <default class="back_thigh"><joint axis="0 1 0" range="-0.5236 4.5379"/></default>
      <default class="calf"><joint axis="0 1 0" range="-2.7227 -0.83776"/></default>
      <default class="foot">
        <geom type="sphere" size="0.022" pos="-0.002 0 -0.213" priority="1" condim="3"
              friction="0.8 0.02 0.01" solref="0.01 1"/>
      </default>
      <default class="thigh_geom"><geom type="box" size="0.1065 0.01225 0.017" pos="0 0 -0.1065" quat="0.707107 0 0.707107 0"/></default>
      <default class="calf_upper"><geom type="cylinder" size="0.013 0.06" pos="0.008 0 -0.06" quat="0.994493 0 -0.104807 0"/></default>
      <default class="calf_lower"><geom type="cylinder" size="0.011 0.0325" pos="0.02 0 -0.148" quat="0.999688 0 0.0249974 0"/></default>
      <default class="hip_geom"><geom type="cylinder" size="0.046 0.02" quat="0.707107 0.707107 0 0"/></default>
    </default>
  </default>

  <worldbody>
    <body name="base" pos="0 0 0.445" childclass="go2">
      <freejoint name="root"/>
      <inertial pos="0.021112 0 -0.005366" quat="-0.000543471 0.713435 -0.00173769 0.700719"
                mass="6.921" diaginertia="0.107027 0.0980771 0.0244531"/>
      <geom name="base_box" type="box" size="0.1881 0.04675 0.057"/>
      <geom name="base_head" type="cylinder" size="0.05 0.045" pos="0.285 0 0.01"/>
      <geom name="base_chin" type="sphere" size="0.047" pos="0.293 0 -0.06"/>

      <body name="FR_hip" pos="0.1934 -0.0465 0">
        <inertial pos="-0.0054 -0.00194 -0.000105" quat="0.497014 -0.499245 0.505462 -0.498237" mass="0.678" diaginertia="0.00088403 0.000596003 0.000479967"/>
        <joint name="FR_hip_joint" class="hip"/>
        <geom class="hip_geom" pos="0 -0.08 0"/>
        <body name="FR_thigh" pos="0 -0.0955 0">
          <inertial pos="-0.00374 0.0223 -0.0327" quat="0.829533 -0.0847635 -0.0200632 -0.551623" mass="1.152" diaginertia="0.00594973 0.00584149 0.000878787"/>
          <joint name="FR_thigh_joint" class="front_thigh"/>
          <geom class="thigh_geom"/>
          <body name="FR_calf" pos="0 0 -0.213">
            <inertial pos="0.00629595 0.000622121 -0.141417" quat="0.710672 -0.00154099 -0.00450087 -0.703508" mass="0.241352" diaginertia="0.0014901 0.00146356 5.31397e-05"/>
            <joint name="FR_calf_joint" class="calf"/>
            <geom class="calf_upper"/>
            <geom class="calf_lower"/>
            <geom name="FR_foot" class="foot"/>
          </body>
        </body>
      </body>

      <body name="FL_hip" pos="0.1934 0.0465 0">
        <inertial pos="-0.0054 0.00194 -0.000105" quat="0.497014 0.499245 0.505462 0.498237" mass="0.678" diaginertia="0.00088403 0.000596003 0.000479967"/>
        <joint name="FL_hip_joint" class="hip"/>
        <geom class="hip_geom" pos="0 0.08 0"/>
        <body name="FL_thigh" pos="0 0.0955 0">
          <inertial pos="-0.00374 -0.0223 -0.0327" quat="0.829533 0.0847635 -0.0200632 0.551623" mass="1.152" diaginertia="0.00594973 0.00584149 0.000878787"/>
          <joint name="FL_thigh_joint" class="front_thigh"/>
          <geom class="thigh_geom"/>
          <body name="FL_calf" pos="0 0 -0.213">
            <inertial pos="0.00629595 -0.000622121 -0.141417" quat="0.710672 0.00154099 -0.00450087 0.703508" mass="0.241352" diaginertia="0.0014901 0.00146356 5.31397e-05"/>
            <joint name="FL_calf_joint" class="calf"/>
            <geom class="calf_upper"/>
            <geom class="calf_lower"/>
            <geom name="FL_foot" class="foot"/>
          </body>
        </body>
      </body>

      <body name="RR_hip" pos="-0.1934 -0.0465 0">
        <inertial pos="0.0054 -0.00194 -0.000105" quat="0.497014 -0.499245 -0.505462 0.498237" mass="0.678" diaginertia="0.00088403 0.000596003 0.000479967"/>
        <joint name="RR_hip_joint" class="hip"/>
        <geom class="hip_geom" pos="0 -0.08 0"/>
        <body name="RR_thigh" pos="0 -0.0955 0">
          <inertial pos="-0.00374 0.0223 -0.0327" quat="0.829533 -0.0847635 -0.0200632 -0.551623" mass="1.152" diaginertia="0.00594973 0.00584149 0.000878787"/>
          <joint name="RR_thigh_joint" class="back_thigh"/>
          <geom class="thigh_geom"/>
          <body name="RR_calf" pos="0 0 -0.213">
            <inertial pos="0.00629595 0.000622121 -0.141417" quat="0.710672 -0.00154099 -0.00450087 -0.703508" mass="0.241352" diaginertia="0.0014901 0.00146356 5.31397e-05"/>
            <joint name="RR_calf_joint" class="calf"/>
            <geom class="calf_upper"/>
            <geom class="calf_lower"/>
            <geom name="RR_foot" class="foot"/>
          </body>
        </body>
      </body>

      <body name="RL_hip" pos="-0.1934 0.0465 0">
        <inertial pos="0.0054 0.00194 -0.000105" quat="0.497014 0.499245 -0.505462 -0.498237" mass="0.678" diaginertia="0.00088403 0.000596003 0.000479967"/>
        <joint name="RL_hip_joint" class="hip"/>
        <geom class="hip_geom" pos="0 0.08 0"/>
        <body name="RL_thigh" pos="0 0.0955 0">
          <inertial pos="-0.00374 -0.0223 -0.0327" quat="0.829533 0.0847635 -0.0200632 0.551623" mass="1.152" diaginertia="0.00594973 0.00584149 0.000878787"/>
          <joint name="RL_thigh_joint" class="back_thigh"/>
          <geom class="thigh_geom"/>
          <body name="RL_calf" pos="0 0 -0.213">
            <inertial pos="0.00629595 -0.000622121 -0.141417" quat="0.710672 0.00154099 -0.00450087 0.703508" mass="0.241352" diaginertia="0.0014901 0.00146356 5.31397e-05"/>
            <joint name="RL_calf_joint" class="calf"/>
            <geom class="calf_upper"/>
            <geom class="calf_lower"/>
            <geom name="RL_foot" class="foot"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="FR_hip" joint="FR_hip_joint" ctrlrange="-23.7 23.7"/>
    <motor name="FR_thigh" joint="FR_thigh_joint" ctrlrange="-23.7 23.7"/>
    <motor name="FR_calf" joint="FR_calf_joint" ctrlrange="-45.43 45.43"/>
    <motor name="FL_hip" joint="FL_hip_joint" ctrlrange="-23.7 23.7"/>
    <motor name="FL_thigh" joint="FL_thigh_joint" ctrlrange="-23.7 23.7"/>
    <motor name="FL_calf" joint="FL_calf_joint" ctrlrange="-45.43 45.43"/>
    <motor name="RR_hip" joint="RR_hip_joint" ctrlrange="-23.7 23.7"/>
    <motor name="RR_thigh" joint="RR_thigh_joint" ctrlrange="-23.7 23.7"/>
    <motor name="RR_calf" joint="RR_calf_joint" ctrlrange="-45.43 45.43"/>
    <motor name="RL_hip" joint="RL_hip_joint" ctrlrange="-23.7 23.7"/>
    <motor name="RL_thigh" joint="RL_thigh_joint" ctrlrange="-23.7 23.7"/>
    <motor name="RL_calf" joint="RL_calf_joint" ctrlrange="-45.43 45.43"/>
  </actuator>
</mujoco>
