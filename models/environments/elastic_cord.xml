<mujoco model="elastic_cord">
  <!-- Imaida & Senda Sec. 4.1 (Table 5, "elastic wall" cases): "the slave arm tip is connected to
       an elastic cord, and the elastic constant is 48 N m/rad at the shoulder joint". A spatial
       tendon from a ground anchor to the slave's tool body with springlength="0 L" (dead band:
       no force below the rest length L, k (length - L) above it), i.e. a one-sided cord.
       Default geometry: anchor 0.5 m below the tip of the 0.7 m arm at q = 0, so the cord is
       perpendicular to the arm and just taut at q = 0 (the paper's natural position x_s = 0,
       Sec. 3.2) and k = 48 / 0.7^2 N/m gives 48 N m/rad about the shoulder. The cord has no
       damping (a tendon damper would also act while slack). Frame: the slave base frame.
       In this standalone file the body "tool_stub" (a slide joint along y) stands in for the
       slave's tool; teleop_sim.environments.attach_environment puts the end on the real tool
       body instead. -->
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="Euler"/>

  <default>
    <default class="elastic_cord">
      <site size="0.006" rgba="0.9 0.4 0.1 1" group="4"/>
      <tendon width="0.003" rgba="0.9 0.4 0.1 1"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="elastic_cord" childclass="elastic_cord" pos="0.7 -0.5 0">
      <site name="anchor"/>
      <geom name="anchor_visual" class="visual" type="cylinder" size="0.012 0.02" rgba="0.3 0.3 0.3 1"/>
    </body>
    <body name="tool_stub" childclass="elastic_cord" pos="0.7 0 0">
      <joint name="stub_slide" type="slide" axis="0 1 0"/>
      <inertial pos="0 0 0" mass="0.1" diaginertia="1e-05 1e-05 1e-05"/>
      <geom name="stub_visual" class="visual" type="sphere" size="0.01" rgba="0.5 0.5 0.5 1"/>
      <site name="tool_end"/>
    </body>
  </worldbody>

  <tendon>
    <spatial name="cord" class="elastic_cord" stiffness="97.959184" springlength="0 0.5">
      <site site="anchor"/>
      <site site="tool_end"/>
    </spatial>
  </tendon>
</mujoco>
