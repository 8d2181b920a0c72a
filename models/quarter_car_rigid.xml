<!--
  Rigid quarter car of Li, Du, Li 2020 (eq. (1)-(5)), Dash & Subudhi 2012 and Yi et al. 2002:
  one mass m travelling along x, one wheel of inertia J and radius R, no suspension.

  Li 2020 Table 1: m = 400 kg (quarter-vehicle mass), J = 1 kg m^2, R = 0.3 m.
  The travelling mass carries the wheel on a vertical slide (tyre spring only), so the same
  abs_mj tyre code gives Fz = m g once settled on a flat road, as the papers assume.
  Other papers' values (Dash: m = 1400/4 kg, J = 0.65, r = 0.31) are set by the scenario:
  vehicle.quarter_mass_kg, vehicle.wheel_inertia_kgm2 and tyre.unloaded_radius_m.
-->
<mujoco model="abs_mj_quarter_car_rigid">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.0005" integrator="Euler" gravity="0 0 -9.81">
    <!-- no energy flag: abs_mj calls mj_energyPos/Vel itself at the start and end of a run; the flag
         would compute them in every step (about 2 % of it) -->
    <flag contact="disable"/>
  </option>
  <default>
    <geom contype="0" conaffinity="0"/>
    <default class="spin">
      <joint type="hinge" axis="0 1 0" frictionloss="0" solreffriction="0.002 1"
             solimpfriction="0.9999 0.9999 0.001"/>
    </default>
  </default>
  <worldbody>
    <light name="sun" pos="0 0 30" dir="0 0 -1" directional="true"/>
    <!-- y = 0.775 m: the wheel runs in the left wheel track of the road (an ISO 8608 road has
         independent left and right tracks at +-0.775 m; between them it interpolates) -->
    <body name="chassis" pos="0 0.775 0.3">
      <joint name="travel" type="slide" axis="1 0 0"/>
      <joint name="heave" type="slide" axis="0 0 1"/>
      <!-- all of m except the wheel's own 1 kg, so that the moving mass is exactly m -->
      <inertial pos="0 0 0" mass="399" diaginertia="1 1 1"/>
      <geom name="body_shell" type="box" size="0.4 0.2 0.2" pos="0 0 0.5" rgba="0.15 0.35 0.75 1"/>
      <site name="imu" pos="0 0 0"/>
      <camera name="chase" mode="trackcom" pos="-4 -2 1.5" xyaxes="0.447 -0.894 0 0.2 0.1 0.97"/>
      <body name="wheel_fl">
        <joint name="spin_fl" class="spin"/>
        <inertial pos="0 0 0" mass="1" diaginertia="0.5 1.0 0.5"/>
        <geom name="tyre_fl" type="cylinder" size="0.3 0.1" euler="1.5707963 0 0" rgba="0.08 0.08 0.08 1" mass="0"/>
        <site name="wheel_center_fl"/>
      </body>
    </body>
  </worldbody>
  <sensor>
    <!-- also makes MuJoCo compute body accelerations every step (the controllers' accelerometer) -->
    <accelerometer name="imu_acc" site="imu"/>
  </sensor>
</mujoco>
