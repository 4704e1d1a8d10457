<!--
  FIRA MiroSot small-league field (3 vs 3) with the ball.

  Field frame: origin at the centre spot, x along the length toward the goal the ally team
  attacks, y across, z up, playing surface at z = 0. The ally team defends the goal at
  x = -0.75 m and attacks the one at x = +0.75 m.

  Dimensions (FIRA MiroSot rules, small league): playing area 1.50 m x 1.30 m; walls 5 cm
  high and 2.5 cm thick; 7 cm x 7 cm corner triangles; goals 40 cm wide and 15 cm deep.
  irss_mj/field.py reads these numbers back from the compiled model.

  Robots are attached by irss_mj/scene.py, which also adds the ball-robot contact pairs
  (class "ball_robot" below).
-->
<mujoco model="mirosot_field">
  <compiler angle="radian" autolimits="true"/>

  <!-- 1/720 s with 12 substeps is exactly 60 Hz control (the task counts control steps as
       integers, irss_mj/tasks/soccer.py). Chosen on measurements (docs/physics.md;
       benchmarks/physics.py, benchmarks/profile_step.py): of 1/960, 1/720, 1/480, 1/360 and
       1/240 s, the cheapest that passes every physics probe and sysid's noise-free
       recovery. Raw mj_step of 3 vs 3 play costs 0.78 x 1/960 s's CPU time per simulated
       second. At 1/720 s the rolling deceleration is within 0.3 % of (5/7) g mu_roll / r at
       0.3 to 2 m/s, one ball-wall impact returns 0.79 to 0.84 of its speed wherever in a
       step the 10 ms contact begins (1/960 s: 0.79 to 0.83) and one ball-robot impact 0.49
       to 0.60 (0.50 to 0.58), with the same means. 1/480 s (0.50 to 0.60 x the cost)
       passes the physics probes with a wider bounce spread (wall 0.77 to 0.89, robot 0.46
       to 0.64) but not tests/test_sysid.py's six-parameter stand fit (noise-free: wheel.kv
       stalls 1 % off; noisy: robot.mass's cost turns ragged): implicitfast drops a motor's
       velocity derivative while it is at its force limit, so the floor spins' rollout jumps
       as the step where a motor leaves the limit moves with the parameters. Euler (no such
       derivative) fits at 1/480 s but returns balls off robots 4 to 5 % slower than 1/960 s
       (criterion 3 %). 1/360 s puts wall bounces past 0.9 and
       tips a robot in random play; 1/240 s returns balls off robots faster than they came.
       implicitfast + Newton: the cheapest stable choice measured (CG, PGS, sparse Jacobians
       cost more; fewer iterations tip a robot pushed into a wall). Elliptic cones:
       pyramidal cones made the ball creep instead of rolling (7 to 20 % slow at 1/480 s);
       elliptic cones match. -->
  <option timestep="0.0013888888888888889" integrator="implicitfast" solver="Newton"
          cone="elliptic" iterations="50" ls_iterations="20"/>

  <visual>
    <global offwidth="1280" offheight="720"/>
    <quality shadowsize="2048"/>
    <headlight ambient="0.3 0.3 0.3" diffuse="0.4 0.4 0.4" specular="0 0 0"/>
  </visual>

  <default>
    <default class="field">
      <default class="floor">
        <!-- Smooth varnished wood. The wheels' priority overrides this friction. -->
        <geom type="plane" contype="1" conaffinity="3" condim="3" friction="0.5 0.005 0.0001"/>
      </default>
      <default class="wall">
        <!-- 5 cm high, 2.5 cm thick (all walls are boxes of half-height 0.025). -->
        <geom type="box" contype="1" conaffinity="1" condim="3" friction="0.3 0.005 0.0001"
              rgba="0.92 0.92 0.92 1"/>
      </default>
      <default class="corner_visual">
        <geom type="mesh" mesh="corner_triangle" contype="0" conaffinity="0" group="0"
              rgba="0.92 0.92 0.92 1"/>
      </default>
      <default class="marking">
        <geom type="box" contype="0" conaffinity="0" group="2" rgba="0.95 0.95 0.95 1"/>
      </default>
    </default>

    <!-- Ball-floor: condim 6 so rolling friction acts. Rolling deceleration of a solid
         sphere is (5/7) g mu_roll / r = 0.328 m/s^2 for mu_roll = 1e-3 m (a golf ball on
         a hard floor: 0.2 to 0.4 m/s^2). Sliding mu 0.3 only acts while the ball slips.
         solref 5 ms critically damped: stiff, no bounce, still >= 2 timesteps.
         solreffriction 20 ms for the friction rows (sliding, torsion, rolling). With the
         normal's 5 ms (3.6 steps), their slip damping 2 / (0.95 x 5 ms) = 421 1/s asks a
         sliding ball for far more friction than mu N. The elliptic cone then raises the
         normal force, and a ball struck to slide at 2 / 3 m/s left the floor by
         2.9 / 6.7 mm at 1/720 s (0.05 / 0.12 mm at 1/5760 s). That hop put it above the
         robots' centres of mass when two robots then squeezed it, which tipped one
         (docs/physics.md). At 20 ms, the smallest of 10, 15, 20 and 30 ms that keeps both
         under 0.5 mm, the hop is 0.23 / 0.45 mm. -->
    <default class="ball_floor">
      <pair condim="6" friction="0.3 0.3 0.0005 0.001 0.001" solref="0.005 1"
            solreffriction="0.02 1"/>
    </default>
    <!-- Ball-wall: direct (negative) solref = -stiffness -damping, per unit effective mass
         (1/s^2 and 1/s), so sysid can identify each separately. A constant impedance
         (solimp dmin = dmax = 0.99) makes the contact a linear spring-damper, so the
         restitution does not depend on the impact speed:
         e = exp(-zeta pi / sqrt(1 - zeta^2)), zeta = b / (2 sqrt(k)).
         k = 1e5 1/s^2: a contact of about 10 ms (omega0 = 316 rad/s, 10 steps).
         b = 45 1/s: zeta = 0.071, e = 0.80 (a golf ball on a painted wooden wall: 0.7 to
         0.9; FieldGeometry.wall_restitution, tested at 0.5 to 2 m/s). -->
    <default class="ball_wall">
      <pair condim="3" friction="0.2 0.2 0.005 0.0001 0.0001" solref="-100000 -45"
            solimp="0.99 0.99 0.001 0.5 2"/>
    </default>
    <!-- Ball-robot: plastic against a golf ball, deader than the wall: b = 136 1/s,
         zeta = 0.215, e = 0.50 (an assumption; sysid refits it). -->
    <default class="ball_robot">
      <pair condim="3" friction="0.3 0.3 0.005 0.0001 0.0001" solref="-100000 -136"
            solimp="0.99 0.99 0.001 0.5 2"/>
    </default>
  </default>

  <asset>
    <texture name="skybox" type="skybox" builtin="gradient" rgb1="0.35 0.4 0.45"
             rgb2="0.05 0.05 0.08" width="256" height="256"/>
    <!-- Dark wooden surface. -->
    <texture name="wood" type="2d" builtin="flat" rgb1="0.16 0.11 0.07" width="64"
             height="64" mark="random" random="0.08" markrgb="0.22 0.15 0.09"/>
    <material name="wood" texture="wood" texrepeat="8 8" reflectance="0.05"/>
    <material name="orange" rgba="1.0 0.45 0.05 1" specular="0.3" shininess="0.5"/>
    <!-- What shows of a corner: the triangle with 7 cm legs inside the field, 5 cm high
         (the collision square below reaches 7 cm beyond the corner, out through the walls). -->
    <mesh name="corner_triangle" vertex="0 0 0  -0.07 0 0  0 -0.07 0  0 0 0.05  -0.07 0 0.05  0 -0.07 0.05"/>
  </asset>

  <worldbody>
    <light name="overhead" pos="0 0 2.5" dir="0 0 -1" directional="true" castshadow="true"
           diffuse="0.6 0.6 0.6"/>
    <light name="fill" pos="0 -2 2" dir="0 1 -1" directional="true" castshadow="false"
           diffuse="0.3 0.3 0.3"/>

    <!-- Top-down: 1.8 m up with the default 45 degree fovy shows the whole field with
         its goals (1.85 m x 1.35 m) at 4:3. -->
    <camera name="top" pos="0 0 1.8" xyaxes="1 0 0 0 1 0"/>
    <!-- Broadcast: from the side, 1.6 m back and 1.2 m up, looking at the centre spot. -->
    <camera name="broadcast" pos="0 -1.6 1.2" xyaxes="1 0 0 0 0.6 0.8"/>

    <geom name="floor" class="floor" size="1.2 1.0 0.05" material="wood"/>

    <!-- Side walls along x at y = +-(0.65 .. 0.675). -->
    <geom name="wall_left" class="wall" pos="0 0.6625 0.025" size="0.775 0.0125 0.025"/>
    <geom name="wall_right" class="wall" pos="0 -0.6625 0.025" size="0.775 0.0125 0.025"/>
    <!-- End walls at x = +-(0.75 .. 0.775), from the goal posts (|y| = 0.2) to the sides. -->
    <geom name="wall_east_left" class="wall" pos="0.7625 0.425 0.025" size="0.0125 0.225 0.025"/>
    <geom name="wall_east_right" class="wall" pos="0.7625 -0.425 0.025" size="0.0125 0.225 0.025"/>
    <geom name="wall_west_left" class="wall" pos="-0.7625 0.425 0.025" size="0.0125 0.225 0.025"/>
    <geom name="wall_west_right" class="wall" pos="-0.7625 -0.425 0.025" size="0.0125 0.225 0.025"/>
    <!-- Goals: 40 cm mouth (|y| < 0.2), 15 cm deep (to |x| = 0.90), walls 2.5 cm thick. -->
    <geom name="goal_east_back" class="wall" pos="0.9125 0 0.025" size="0.0125 0.225 0.025"/>
    <geom name="goal_east_left" class="wall" pos="0.8375 0.2125 0.025" size="0.0875 0.0125 0.025"/>
    <geom name="goal_east_right" class="wall" pos="0.8375 -0.2125 0.025" size="0.0875 0.0125 0.025"/>
    <geom name="goal_west_back" class="wall" pos="-0.9125 0 0.025" size="0.0125 0.225 0.025"/>
    <geom name="goal_west_left" class="wall" pos="-0.8375 0.2125 0.025" size="0.0875 0.0125 0.025"/>
    <geom name="goal_west_right" class="wall" pos="-0.8375 -0.2125 0.025" size="0.0875 0.0125 0.025"/>
    <!-- Corner triangles with 7 cm legs: a square of half-size 0.07 / sqrt(2) = 0.0494975,
         centred on the corner and turned 45 degrees, cuts exactly that triangle off. The
         squares collide but are not drawn (group 3); the corner_*_visual triangles are
         drawn and do not collide. -->
    <geom name="corner_ne" class="wall" group="3" pos="0.75 0.65 0.025" size="0.0494975 0.0494975 0.025" euler="0 0 0.785398"/>
    <geom name="corner_nw" class="wall" group="3" pos="-0.75 0.65 0.025" size="0.0494975 0.0494975 0.025" euler="0 0 0.785398"/>
    <geom name="corner_se" class="wall" group="3" pos="0.75 -0.65 0.025" size="0.0494975 0.0494975 0.025" euler="0 0 0.785398"/>
    <geom name="corner_sw" class="wall" group="3" pos="-0.75 -0.65 0.025" size="0.0494975 0.0494975 0.025" euler="0 0 0.785398"/>
    <geom name="corner_ne_visual" class="corner_visual" pos="0.75 0.65 0"/>
    <geom name="corner_nw_visual" class="corner_visual" pos="-0.75 0.65 0" euler="0 0 1.5707963"/>
    <geom name="corner_sw_visual" class="corner_visual" pos="-0.75 -0.65 0" euler="0 0 3.1415927"/>
    <geom name="corner_se_visual" class="corner_visual" pos="0.75 -0.65 0" euler="0 0 -1.5707963"/>

    <!-- Markings (visual only, 1 cm wide): halfway line, goal lines, goal areas
         (15 cm x 50 cm) and penalty areas (35 cm x 80 cm). -->
    <geom name="halfway_line" class="marking" pos="0 0 0.0005" size="0.005 0.65 0.0005"/>
    <geom name="goal_area_east" class="marking" pos="0.6 0 0.0005" size="0.005 0.25 0.0005"/>
    <geom name="goal_area_west" class="marking" pos="-0.6 0 0.0005" size="0.005 0.25 0.0005"/>
    <geom name="goal_area_east_left" class="marking" pos="0.675 0.25 0.0005" size="0.075 0.005 0.0005"/>
    <geom name="goal_area_east_right" class="marking" pos="0.675 -0.25 0.0005" size="0.075 0.005 0.0005"/>
    <geom name="goal_area_west_left" class="marking" pos="-0.675 0.25 0.0005" size="0.075 0.005 0.0005"/>
    <geom name="goal_area_west_right" class="marking" pos="-0.675 -0.25 0.0005" size="0.075 0.005 0.0005"/>
    <geom name="penalty_area_east" class="marking" pos="0.4 0 0.0005" size="0.005 0.4 0.0005"/>
    <geom name="penalty_area_west" class="marking" pos="-0.4 0 0.0005" size="0.005 0.4 0.0005"/>
    <geom name="penalty_east_left" class="marking" pos="0.575 0.4 0.0005" size="0.175 0.005 0.0005"/>
    <geom name="penalty_east_right" class="marking" pos="0.575 -0.4 0.0005" size="0.175 0.005 0.0005"/>
    <geom name="penalty_west_left" class="marking" pos="-0.575 0.4 0.0005" size="0.175 0.005 0.0005"/>
    <geom name="penalty_west_right" class="marking" pos="-0.575 -0.4 0.0005" size="0.175 0.005 0.0005"/>

    <!-- Goal mouths: the goal-line segment |y| < 0.2 at each end. A goal counts when the
         ball is wholly past the line inside the mouth (irss_mj/field.py). -->
    <site name="ally_goal" type="box" pos="-0.75 0 0.025" size="0.001 0.2 0.025"
          rgba="0.1 0.3 0.95 0.3" group="4"/>
    <site name="opponent_goal" type="box" pos="0.75 0 0.025" size="0.001 0.2 0.025"
          rgba="0.95 0.85 0.1 0.3" group="4"/>

    <!-- Orange golf ball: radius 21.35 mm, 46 g (R&A / USGA limits: >= 42.67 mm diameter,
         <= 45.93 g), a solid sphere. condim 6 for rolling friction; all its contacts are
         the explicit pairs below, so its own contype is 0. -->
    <body name="ball" pos="0 0 0.02135">
      <freejoint name="ball"/>
      <geom name="ball" type="sphere" size="0.02135" mass="0.046" material="orange"
            contype="0" conaffinity="0" condim="6"/>
    </body>
  </worldbody>

  <contact>
    <pair name="ball_floor" class="ball_floor" geom1="ball" geom2="floor"/>
    <pair name="ball_wall_left" class="ball_wall" geom1="ball" geom2="wall_left"/>
    <pair name="ball_wall_right" class="ball_wall" geom1="ball" geom2="wall_right"/>
    <pair name="ball_wall_east_left" class="ball_wall" geom1="ball" geom2="wall_east_left"/>
    <pair name="ball_wall_east_right" class="ball_wall" geom1="ball" geom2="wall_east_right"/>
    <pair name="ball_wall_west_left" class="ball_wall" geom1="ball" geom2="wall_west_left"/>
    <pair name="ball_wall_west_right" class="ball_wall" geom1="ball" geom2="wall_west_right"/>
    <pair name="ball_goal_east_back" class="ball_wall" geom1="ball" geom2="goal_east_back"/>
    <pair name="ball_goal_east_left" class="ball_wall" geom1="ball" geom2="goal_east_left"/>
    <pair name="ball_goal_east_right" class="ball_wall" geom1="ball" geom2="goal_east_right"/>
    <pair name="ball_goal_west_back" class="ball_wall" geom1="ball" geom2="goal_west_back"/>
    <pair name="ball_goal_west_left" class="ball_wall" geom1="ball" geom2="goal_west_left"/>
    <pair name="ball_goal_west_right" class="ball_wall" geom1="ball" geom2="goal_west_right"/>
    <pair name="ball_corner_ne" class="ball_wall" geom1="ball" geom2="corner_ne"/>
    <pair name="ball_corner_nw" class="ball_wall" geom1="ball" geom2="corner_nw"/>
    <pair name="ball_corner_se" class="ball_wall" geom1="ball" geom2="corner_se"/>
    <pair name="ball_corner_sw" class="ball_wall" geom1="ball" geom2="corner_sw"/>
  </contact>
</mujoco>
