<!--
  abs-mj full car: a mid-size passenger car for ABS work.

  Mauer's elastic quarter car (IEEE Trans. Fuzzy Syst. 3(4), 1995, Fig. 1) generalised to four
  corners: sprung body on a free joint; per corner a vertical suspension travel (spring K1, damper B1,
  bump stops), a fore-aft compliance of the wheel carrier (Mauer's K_L), and a spinning wheel with
  wheel-plus-rotor inertia; the front knuckles steer through position actuators.

  MuJoCo contact is disabled: every tyre force is computed by abs_mj (abs_mj/tyre_force.py) and
  applied in a MuJoCo control callback at the contact patch. Brake torque is applied by abs_mj as
  the spin joint's dry friction (dof_frictionloss), so a stopped wheel holds and a brake never
  drives a wheel backwards.

  Numbers (mid-size D-segment sedan, e.g. VW Passat B8 / Toyota Camry class; docs/reference.md
  "Vehicle"):
    total mass 1500 kg = sprung 1350 kg + unsprung 2 x 40 kg (front) + 2 x 35 kg (rear)
    wheelbase L = 2.70 m, static axle split 58/42 front/rear (front-engined car):
      CG to front axle a = 0.42 L = 1.134 m, to rear axle b = 1.566 m
    CG height of the whole car h = 0.55 m: sprung CG at 0.578 m with unsprung CGs at 0.30 m
    track 1.55 m front and rear
    tyre 205/55 R16: unloaded radius 8 in + 0.55 x 205 mm = 0.316 m, vertical stiffness
      250 kN/m (typical passenger tyre 200-300 kN/m), in abs_mj.tyre_force.TyreParams
    wheel + brake rotor spin inertia 1.0 kg m^2 (docs/reference.md: 0.8-1.2)
    sprung inertia Ixx 500, Iyy 2300, Izz 2500 kg m^2 (Izz ~ m a b for a sedan)
    ride frequencies 1.25 Hz front, 1.45 Hz rear (comfort-tuned sedan): wheel rates
      k = (2 pi f)^2 m_corner = 25 kN/m front, 23 kN/m rear; damping ratio ~0.3
    springref puts the spring's free length so that the design ride height (q = 0) carries the
      static corner load: springref = -F_sprung_corner / k (3876 N front, 2747 N rear)
    bump stops: +-80 mm travel, then a 200 kN/m stop (MuJoCo soft joint limit, direct stiffness)
    anti-roll bars: fixed tendons (left - right travel) with 15 kN/m front, 5 kN/m rear;
      set the tendon stiffness to 0 to remove them
    wheel-carrier longitudinal compliance K_L = 500 kN/m (about 2 mm per kN of brake force, within
      the 0.5-2 mm/kN of passenger car axles), damping 1300 N s/m

  Frames: x forward, y left, z up. Positive spin about +y rolls the wheel forward.
-->
<mujoco model="abs_mj_car">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.0005" integrator="Euler" gravity="0 0 -9.81">
    <!-- no energy flag: abs_mj calls mj_energyPos/Vel itself at the start and end of a run; the flag
         would compute them in every step (about 2 % of it) -->
    <flag contact="disable"/>
  </option>
  <size memory="2M"/>

  <visual>
    <global offwidth="1280" offheight="720"/>
    <quality shadowsize="2048"/>
  </visual>

  <default>
    <geom contype="0" conaffinity="0" group="1"/>
    <site group="3" size="0.02"/>
    <default class="tyre">
      <geom type="cylinder" size="0.316 0.1025" euler="1.5707963 0 0" rgba="0.08 0.08 0.08 1" mass="0"/>
    </default>
    <default class="rim">
      <geom type="cylinder" size="0.2 0.105" euler="1.5707963 0 0" rgba="0.7 0.7 0.72 1" mass="0"/>
    </default>
    <default class="susp_front">
      <joint type="slide" axis="0 0 1" stiffness="25000" springref="-0.15504" damping="1900"
             range="-0.08 0.08" solreflimit="-200000 -3000"/>
    </default>
    <default class="susp_rear">
      <joint type="slide" axis="0 0 1" stiffness="23000" springref="-0.11943" damping="1500"
             range="-0.08 0.08" solreflimit="-200000 -3000"/>
    </default>
    <default class="compliance">
      <joint type="slide" axis="1 0 0" stiffness="500000" damping="1300" range="-0.03 0.03"
             solreflimit="-2000000 -5000"/>
    </default>
    <default class="steer">
      <joint type="hinge" axis="0 0 1" damping="150" range="-0.6 0.6"/>
    </default>
    <default class="spin">
      <!-- frictionloss is written every physics step by abs_mj (brake torque [N m]).
           A stiff friction constraint keeps a held wheel from creeping. -->
      <joint type="hinge" axis="0 1 0" frictionloss="0" solreffriction="0.002 1"
             solimpfriction="0.9999 0.9999 0.001"/>
    </default>
  </default>

  <worldbody>
    <light name="sun" pos="0 0 30" dir="0 0 -1" directional="true" castshadow="true"/>

    <body name="chassis" pos="0 0 0.5778">
      <freejoint name="chassis_free"/>
      <!-- sprung mass at x = +0.014 m so that the whole car's CG lies at x = 0 (58/42 split) -->
      <inertial pos="0.014 0 0" mass="1350" diaginertia="500 2300 2500"/>
      <geom name="body_shell" type="box" size="2.3 0.88 0.35" pos="0.0 0 0.22" rgba="0.15 0.35 0.75 1"/>
      <geom name="cabin" type="box" size="1.1 0.8 0.25" pos="-0.25 0 0.78" rgba="0.55 0.7 0.9 0.6"/>
      <site name="cg" pos="0.014 0 0"/>
      <site name="imu" pos="0.014 0 0"/>
      <camera name="chase" mode="trackcom" pos="-9 -3 2.6" xyaxes="0.316 -0.949 0 0.2 0.066 0.978"/>
      <camera name="top" mode="trackcom" pos="0 0 25" xyaxes="1 0 0 0 1 0"/>

      <!-- front left -->
      <body name="corner_fl" pos="1.134 0.775 -0.2778">
        <joint name="susp_fl" class="susp_front"/>
        <inertial pos="0 0 0" mass="12" diaginertia="0.2 0.2 0.2"/>
        <body name="knuckle_fl">
          <joint name="steer_fl" class="steer"/>
          <inertial pos="0 0 0" mass="6" diaginertia="0.05 0.05 0.05"/>
          <body name="hub_fl">
            <joint name="compliance_fl" class="compliance"/>
            <inertial pos="0 0 0" mass="4" diaginertia="0.02 0.02 0.02"/>
            <body name="wheel_fl">
              <joint name="spin_fl" class="spin"/>
              <inertial pos="0 0 0" mass="18" diaginertia="0.55 1.0 0.55"/>
              <geom name="tyre_fl" class="tyre"/>
              <geom name="rim_fl" class="rim"/>
              <site name="wheel_center_fl"/>
            </body>
          </body>
        </body>
      </body>

      <!-- front right -->
      <body name="corner_fr" pos="1.134 -0.775 -0.2778">
        <joint name="susp_fr" class="susp_front"/>
        <inertial pos="0 0 0" mass="12" diaginertia="0.2 0.2 0.2"/>
        <body name="knuckle_fr">
          <joint name="steer_fr" class="steer"/>
          <inertial pos="0 0 0" mass="6" diaginertia="0.05 0.05 0.05"/>
          <body name="hub_fr">
            <joint name="compliance_fr" class="compliance"/>
            <inertial pos="0 0 0" mass="4" diaginertia="0.02 0.02 0.02"/>
            <body name="wheel_fr">
              <joint name="spin_fr" class="spin"/>
              <inertial pos="0 0 0" mass="18" diaginertia="0.55 1.0 0.55"/>
              <geom name="tyre_fr" class="tyre"/>
              <geom name="rim_fr" class="rim"/>
              <site name="wheel_center_fr"/>
            </body>
          </body>
        </body>
      </body>

      <!-- rear left: no steering joint; the knuckle is welded to the corner -->
      <body name="corner_rl" pos="-1.566 0.775 -0.2778">
        <joint name="susp_rl" class="susp_rear"/>
        <inertial pos="0 0 0" mass="15" diaginertia="0.2 0.2 0.2"/>
        <body name="hub_rl">
          <joint name="compliance_rl" class="compliance"/>
          <inertial pos="0 0 0" mass="4" diaginertia="0.02 0.02 0.02"/>
          <body name="wheel_rl">
            <joint name="spin_rl" class="spin"/>
            <inertial pos="0 0 0" mass="16" diaginertia="0.5 1.0 0.5"/>
            <geom name="tyre_rl" class="tyre"/>
            <geom name="rim_rl" class="rim"/>
            <site name="wheel_center_rl"/>
          </body>
        </body>
      </body>

      <!-- rear right -->
      <body name="corner_rr" pos="-1.566 -0.775 -0.2778">
        <joint name="susp_rr" class="susp_rear"/>
        <inertial pos="0 0 0" mass="15" diaginertia="0.2 0.2 0.2"/>
        <body name="hub_rr">
          <joint name="compliance_rr" class="compliance"/>
          <inertial pos="0 0 0" mass="4" diaginertia="0.02 0.02 0.02"/>
          <body name="wheel_rr">
            <joint name="spin_rr" class="spin"/>
            <inertial pos="0 0 0" mass="16" diaginertia="0.5 1.0 0.5"/>
            <geom name="tyre_rr" class="tyre"/>
            <geom name="rim_rr" class="rim"/>
            <site name="wheel_center_rr"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <tendon>
    <!-- anti-roll bars: force on each side = -k (q_left - q_right) -->
    <fixed name="arb_front" stiffness="15000">
      <joint joint="susp_fl" coef="1"/>
      <joint joint="susp_fr" coef="-1"/>
    </fixed>
    <fixed name="arb_rear" stiffness="5000">
      <joint joint="susp_rl" coef="1"/>
      <joint joint="susp_rr" coef="-1"/>
    </fixed>
  </tendon>

  <actuator>
    <!-- road-wheel angle [rad]; the steering ratio is applied by abs_mj (steering wheel angle / 16) -->
    <position name="steer_fl" joint="steer_fl" kp="20000" ctrlrange="-0.6 0.6"/>
    <position name="steer_fr" joint="steer_fr" kp="20000" ctrlrange="-0.6 0.6"/>
  </actuator>

  <sensor>
    <accelerometer name="imu_acc" site="imu"/>
    <gyro name="imu_gyro" site="imu"/>
    <framepos name="cg_pos" objtype="site" objname="cg"/>
  </sensor>
</mujoco>
