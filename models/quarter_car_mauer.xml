<!--
  Elastic quarter car of Mauer 1995 (IEEE Trans. Fuzzy Syst. 3(4), Fig. 1).

  Vertical: sprung quarter mass M over unsprung mass m through suspension spring K1 and damper B1
  (with bump stops, Mauer's "nonlinear springs"); the tyre spring KT and damper act between m and
  the road (computed by abs_mj.tyre_force). Horizontal: the modified quarter mass M_L carries the
  wheel carrier through the longitudinal elasticity K_L; the wheel of inertia I spins on the carrier.
  Effective radius R(t) = R0 - z0 + z1 is the loaded radius computed by the tyre code
  (z0 road height, z1 wheel-centre displacement).

  Mauer gives no numerical table; values are a quarter of his 1700 kg car: M = 385 kg sprung,
  m = 40 kg unsprung (12 kg carrier + 28 kg hub and wheel), K1 = 30 kN/m, B1 = 2 kN s/m,
  K_L = 500 kN/m, I = 1.2 kg m^2, R0 = 0.30 m.
  The load transfer F_B h / L of Fig. 1 is applied by abs_mj as a vertical force on the sprung mass
  (VehicleSpec.load_transfer_h_over_l).
-->
<mujoco model="abs_mj_quarter_car_mauer">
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
    <body name="chassis" pos="0 0.775 0.55">
      <joint name="travel" type="slide" axis="1 0 0"/>
      <joint name="heave" type="slide" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="385" diaginertia="1 1 1"/>
      <geom name="body_shell" type="box" size="0.4 0.2 0.15" pos="0 0 0.2" rgba="0.15 0.35 0.75 1"/>
      <site name="cg"/>
      <site name="imu" pos="0 0 0"/>
      <camera name="chase" mode="trackcom" pos="-4 -2 1.5" xyaxes="0.447 -0.894 0 0.2 0.1 0.97"/>
      <!-- springref: design height q = 0 carries the sprung weight 385 g = 3776.9 N at K1 = 30 kN/m -->
      <body name="corner_fl" pos="0 0 -0.25">
        <joint name="susp_fl" type="slide" axis="0 0 1" stiffness="30000" springref="-0.125896"
               damping="2000" range="-0.08 0.08" solreflimit="-200000 -3000"/>
        <inertial pos="0 0 0" mass="12" diaginertia="0.1 0.1 0.1"/>
        <body name="hub_fl">
          <joint name="compliance_fl" type="slide" axis="1 0 0" stiffness="500000" damping="1300"
                 range="-0.03 0.03" solreflimit="-2000000 -5000"/>
          <inertial pos="0 0 0" mass="4" diaginertia="0.02 0.02 0.02"/>
          <body name="wheel_fl">
            <joint name="spin_fl" class="spin"/>
            <inertial pos="0 0 0" mass="24" diaginertia="0.6 1.2 0.6"/>
            <geom name="tyre_fl" type="cylinder" size="0.3 0.1" euler="1.5707963 0 0" rgba="0.08 0.08 0.08 1" mass="0"/>
            <site name="wheel_center_fl"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <sensor>
    <!-- also makes MuJoCo compute body accelerations every step (the controllers' accelerometer) -->
    <accelerometer name="imu_acc" site="imu"/>
  </sensor>
</mujoco>
