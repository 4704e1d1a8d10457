<!--
  One MiroSot robot: a 7.5 cm cube on two wheels (differential drive), two frictionless
  casters, two magnetic field generator (MFG) coils.

  Frame: body x forward, y left, z up; origin on the floor under the centre of the cube,
  so the body position is the robot's field position and its yaw its heading.

  The scene (irss_mj/scene.py) loads this file once per robot and attaches it with a
  prefix such as "ally0/", sets the team colour and adds the ball-robot contact pairs.
  Units: SI (m, kg, s, N, rad).
-->
<mujoco model="mirosot_robot">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="robot">
      <!-- Collision bits: chassis (contype 1) touches walls, other robots and the floor;
           wheels and casters (contype 2) touch only the floor, whose conaffinity has bit 2.
           The ball has no contype of its own: its contacts are explicit pairs. -->
      <geom contype="1" conaffinity="1" condim="3" friction="0.3 0.005 0.0001"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" mass="0"/>
      </default>
      <default class="chassis">
        <!-- Plastic/aluminium body against walls and robots: mu 0.3 (a typical
             plastic-on-wood value; sysid can refit it). Mass set by the inertial below. -->
        <geom type="box" group="3" mass="0" rgba="0.15 0.15 0.15 1"/>
      </default>
      <default class="wheel">
        <!-- Rubber tyre on a wooden floor: mu about 1.0. priority 1 beats the floor's
             friction (MuJoCo otherwise takes the element-wise max of both geoms).
             Sphere wheels: about 45% cheaper than cylinders and they roll at the ideal
             rate (measured on a probe model; tests/test_physics.py checks the spin
             rate). condim 3: no torsional friction needed. -->
        <geom type="sphere" size="0.02" contype="2" conaffinity="0" condim="3" priority="1"
              friction="1.0 0.005 0.0001" group="3" mass="0.02"/>
        <!-- Small viscous loss in the gearbox; the velocity servo dominates anyway. -->
        <joint type="hinge" axis="0 1 0" damping="1e-5" armature="2e-6"/>
      </default>
      <default class="caster">
        <!-- Frictionless ball casters (condim 1), priority 2 so condim 1 wins. They sit
             1.5 mm above the floor so the wheels carry the weight; they only catch the
             robot when it pitches. -->
        <geom type="sphere" size="0.005" contype="2" conaffinity="0" condim="1" priority="2"
              friction="0 0 0" group="3"/>
      </default>
      <default class="coil">
        <site type="cylinder" size="0.006 0.002" rgba="0.8 0.5 0.1 1" group="4"/>
      </default>
    </default>
    <!-- Wheel motors as velocity servos behind a first-order command filter: a <general>
         actuator equivalent to <velocity kv="10"> (gain kv on the filtered command, bias -kv
         on the rim speed) whose activation follows ctrl with time constant tau
         (dyntype filterexact, dynprm = tau; integrated exactly, so it is stable at any
         timestep). gear = wheel radius (0.02 m), so ctrl is the rim speed in m/s and the
         actuator force is the rim force in N.
         ctrlrange +-2.5 m/s: top speed of a MiroSot robot (2 to 3 m/s).
         forcerange +-1.2 N per wheel: 6 m/s^2 peak acceleration for the 0.4 kg robot,
           under the no-slip limit mu m g / 2 = 1.96 N per wheel.
         kv 10 N s/m: mechanical time constant (m/2)/kv = 20 ms, a small geared DC motor.
         tau 5 ms: the motor driver's command filter and current loop (an assumption: small
           geared DC motors have electrical time constants of 1 to 5 ms; sysid refits it).
           It delays the response by about a quarter of the mechanical time constant, so
           the robot behaves as with the plain velocity servo to within a few mm. -->
    <default class="wheel_motor">
      <general dyntype="filterexact" dynprm="0.005" gaintype="fixed" gainprm="10"
               biastype="affine" biasprm="0 0 -10" gear="0.02" ctrlrange="-2.5 2.5"
               forcerange="-1.2 1.2"/>
    </default>
  </default>

  <worldbody>
    <body name="chassis" childclass="robot">
      <freejoint name="root"/>
      <!-- 0.4 kg in all with the two 20 g wheels (an assumption: MiroSot robots weigh 0.3
           to 0.6 kg; sysid refits it). The explicit inertial covers every geom of this body
           (casters included). Centre of mass low, at axle height, so the robot does not
           tip on braking. Inertia of a uniform 0.36 kg, 7.5 cm cube: m a^2 / 6. -->
      <inertial pos="0 0 0.02" mass="0.36" diaginertia="3.4e-4 3.4e-4 3.4e-4"/>
      <!-- 7.5 cm cube, the MiroSot size limit; 4 mm ground clearance. -->
      <geom name="chassis" class="chassis" size="0.0375 0.0375 0.0375" pos="0 0 0.0415"/>
      <geom name="body_visual" class="visual" type="box" size="0.0375 0.0375 0.0375"
            pos="0 0 0.0415" rgba="0.12 0.12 0.12 1"/>
      <!-- Team and robot identification patches on the lid (as for an overhead camera). -->
      <geom name="team_patch" class="visual" type="box" size="0.0375 0.018 0.001"
            pos="0 0.0195 0.0795" rgba="0.1 0.3 0.95 1"/>
      <geom name="id_patch" class="visual" type="box" size="0.0375 0.018 0.001"
            pos="0 -0.0195 0.0795" rgba="0.9 0.9 0.9 1"/>
      <!-- Forward marker so the heading reads on video. -->
      <geom name="nose" class="visual" type="box" size="0.004 0.03 0.0012"
            pos="0.033 0 0.0800" rgba="0.95 0.1 0.1 1"/>

      <!-- Wheels: radius 2 cm, track width 5.5 cm (wheel centres at y = +-2.75 cm). -->
      <body name="wheel_left" pos="0 0.0275 0.02">
        <joint name="wheel_left" class="wheel"/>
        <geom name="wheel_left" class="wheel"/>
        <geom class="visual" type="cylinder" size="0.02 0.004" pos="0 0.006 0"
              euler="1.5708 0 0" rgba="0.05 0.05 0.05 1"/>
      </body>
      <body name="wheel_right" pos="0 -0.0275 0.02">
        <joint name="wheel_right" class="wheel"/>
        <geom name="wheel_right" class="wheel"/>
        <geom class="visual" type="cylinder" size="0.02 0.004" pos="0 -0.006 0"
              euler="1.5708 0 0" rgba="0.05 0.05 0.05 1"/>
      </body>

      <!-- Casters front and back, bottoms at z = 1.5 mm. -->
      <geom name="caster_front" class="caster" pos="0.03 0 0.0065"/>
      <geom name="caster_back" class="caster" pos="-0.03 0 0.0065"/>

      <!-- MFG coils, left and right, 6.5 cm apart, 2 cm above the floor (so about 3 cm
           above wires buried 1 cm deep). Vertical axis. -->
      <site name="coil_left" class="coil" pos="0 0.0325 0.02"/>
      <site name="coil_right" class="coil" pos="0 -0.0325 0.02"/>
    </body>
  </worldbody>

  <actuator>
    <general name="wheel_left" class="wheel_motor" joint="wheel_left"/>
    <general name="wheel_right" class="wheel_motor" joint="wheel_right"/>
  </actuator>
</mujoco>
