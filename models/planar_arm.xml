<!--
  Three-joint planar arm of Butz & Herbort (GECCO 2008), section 4, footnote 3
  (after Bullock, Grossberg & Guenther 1993).

  Units: lengths in "arm units" (the paper's), angles in degrees (compiler angle="degree";
  MuJoCo stores radians internally, so qpos, Jacobians and actuator ctrl are in radians).

  Layout: the arm lies in the horizontal xy plane with its base at the world origin and all
  hinge axes along +z, so gravity (-z) produces no joint torque. With every joint at 0 the arm
  points along +x and the hand is at (3.6, 0); the hand position is then
    x = sum_k l_k cos(theta_1 + ... + theta_k),  y = sum_k l_k sin(theta_1 + ... + theta_k).

  Two ways to drive it (tasks/arm.py):
    kinematic - qpos is set directly and only kinematics is computed;
    dynamic   - position servos on the joints are given the wanted posture and the arm is simulated.
-->
<mujoco model="planar_arm">
  <compiler angle="degree" autolimits="true"/>

  <!-- implicitfast integrates the joint damping implicitly, so the stiff servos stay stable at the
       default 2 ms step. Nothing collides: the arm is planar and the target is only a marker. -->
  <option timestep="0.002" integrator="implicitfast">
    <flag contact="disable"/>
  </option>

  <!-- Offscreen buffer large enough for 1024 x 1024 renders. -->
  <visual>
    <global offwidth="1024" offheight="1024"/>
    <headlight diffuse="0.4 0.4 0.4" ambient="0.3 0.3 0.3" specular="0 0 0"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" width="512" height="512"
             rgb1="0.25 0.27 0.3" rgb2="0.3 0.32 0.35"/>
    <!-- texrepeat 4 over the 8 x 8 floor: checker squares of one arm unit -->
    <material name="floor" texture="grid" texrepeat="4 4" reflectance="0"/>
    <material name="limb" rgba="0.55 0.6 0.7 1"/>
    <material name="joint" rgba="0.2 0.22 0.25 1"/>
    <!-- Marker colours are far apart (red vs green) so renders can find them by pixel colour. -->
    <material name="hand" rgba="0.9 0.1 0.1 1"/>
    <material name="target" rgba="0.1 0.8 0.1 1"/>
  </asset>

  <default>
    <default class="arm">
      <!-- Hinges about the plane normal; limits from the paper are set per joint below. -->
      <joint type="hinge" axis="0 0 1" limited="true"/>
      <!-- Limb radius 0.04: thin against the 0.8 hand limb, visible in a 3.6-radius overhead view. -->
      <geom type="capsule" size="0.04" material="limb" contype="0" conaffinity="0"/>

      <!-- Servo tuning. Each limb is a uniform rod of one mass unit per arm unit of length
           (masses 1.4, 1.4, 0.8). The largest inertia a joint sees is with the arm stretched:
           15.6 (shoulder), 3.6 (elbow), 0.18 (wrist) mass * arm unit^2, rounded up to I = 16, 4, 0.2.
           For a natural frequency w = 40 rad/s at that inertia: kp = I w^2 = 1600 I, and joint
           damping 2 I w = 80 I makes each servo critically damped there (coupling between the
           joints aside) and over-damped in every other posture, so it settles without ringing:
           a 1.8 degree command settles to 1e-3 degrees in about 0.4 s (200 steps).
           w * timestep = 0.08 is well inside what the integrator resolves.
           tests/test_arm.py checks that commanded postures are reached. -->
      <default class="shoulder">
        <joint range="-60 150" damping="1280"/>
        <position kp="25600" inheritrange="1"/>
      </default>
      <default class="elbow">
        <joint range="0 150" damping="320"/>
        <position kp="6400" inheritrange="1"/>
      </default>
      <default class="wrist">
        <joint range="-10 150" damping="16"/>
        <position kp="320" inheritrange="1"/>
      </default>
    </default>

    <default class="marker">
      <site type="sphere" group="0"/>
    </default>
  </default>

  <worldbody>
    <!-- Directional light straight down plus the headlight: even lighting, no shadows to hide markers. -->
    <light name="overhead" pos="0 0 10" dir="0 0 -1" directional="true" castshadow="false"
           diffuse="0.4 0.4 0.4" specular="0 0 0"/>
    <!-- Looks straight down (-z, image up = +y). With fovy 45 and height 10 the view spans
         10 * tan(22.5 deg) = 4.14 arm units from the centre: the whole 3.6-radius workspace. -->
    <camera name="overhead" pos="0 0 10" fovy="45"/>

    <!-- Floor half-size 4: just beyond the 3.6 reach. Purely visual (contacts are disabled). -->
    <geom name="floor" type="plane" size="4 4 0.1" material="floor" contype="0" conaffinity="0"/>

    <!-- The arm floats a limb radius above the floor, so the capsules just touch it. -->
    <body name="base" pos="0 0 0.04" childclass="arm">
      <!-- Base and joint discs (radius 0.12 / 0.07, half-height a limb radius) only mark the joints;
           the joint discs are massless so each limb stays a uniform rod. The base is fixed. -->
      <geom name="base" type="cylinder" size="0.12 0.04" material="joint"/>

      <body name="upper_arm">
        <joint name="shoulder" class="shoulder"/>
        <geom name="upper_arm" fromto="0 0 0 1.4 0 0" mass="1.4"/>

        <!-- 1.4: upper arm length -->
        <body name="forearm" pos="1.4 0 0">
          <joint name="elbow" class="elbow"/>
          <geom name="elbow" type="cylinder" size="0.07 0.04" material="joint" mass="0"/>
          <geom name="forearm" fromto="0 0 0 1.4 0 0" mass="1.4"/>

          <!-- 1.4: forearm length -->
          <body name="hand_limb" pos="1.4 0 0">
            <joint name="wrist" class="wrist"/>
            <geom name="wrist" type="cylinder" size="0.07 0.04" material="joint" mass="0"/>
            <geom name="hand_limb" fromto="0 0 0 0.8 0 0" mass="0.8"/>
            <!-- 0.8: hand limb length; the hand (end point) is at its tip. Raised 0.05 so it is
                 drawn above the limb; the xy position is what the tasks read. -->
            <site name="hand" class="marker" pos="0.8 0 0.05" size="0.06" material="hand"/>
          </body>
        </body>
      </body>
    </body>

    <!-- Goal marker on a mocap body: moved freely by writing mocap_pos, never simulated.
         Radius 0.05 is the paper's success radius, so the hand is "at the goal" once its centre
         lies inside the green disc. Drawn below the arm so the hand covers it on arrival. -->
    <!-- pos: an arbitrary first place (inside the workspace, 0.01 above the floor); tasks move it. -->
    <body name="target" mocap="true" pos="2 0 0.01">
      <site name="target" class="marker" size="0.05" material="target"/>
    </body>
  </worldbody>

  <actuator>
    <!-- Position servos; ctrl is the wanted joint angle (radians), ctrlrange = the joint range. -->
    <position name="shoulder" joint="shoulder" class="shoulder"/>
    <position name="elbow" joint="elbow" class="elbow"/>
    <position name="wrist" joint="wrist" class="wrist"/>
  </actuator>
</mujoco>
