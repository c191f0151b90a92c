<mujoco model="thesis_uav_wing">
  <compiler angle="radian"/>

  <option timestep="0.0002" gravity="0 0 0"/>

  <worldbody>
    <site name="root"/>
    <body name="seg1" pos="0 -0.25 0">
      <inertial pos="0 -0.25 0" mass="0.375" diaginertia="0.0078125 0.05 0.0578096"/>
      <joint name="flap1" stiffness="95252.5" damping="595.932" axis="-1 0 0"/>
      <joint name="twist1" stiffness="29402.5" damping="18.1392" axis="0 -1 0"/>
      <geom size="0.5 0.25 0.02" pos="0 -0.25 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
      <site name="node1" pos="0 -0.25 0"/>
      <body name="seg2" pos="0 -0.5 0">
        <inertial pos="0 -0.25 0" mass="0.375" diaginertia="0.0078125 0.05 0.0578096"/>
        <joint name="flap2" stiffness="121331" damping="759.088" axis="-1 0 0"/>
        <joint name="twist2" stiffness="40358.8" damping="24.8984" axis="0 -1 0"/>
        <geom size="0.5 0.25 0.02" pos="0 -0.25 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
        <site name="node2" pos="0 -0.25 0"/>
        <body name="seg3" pos="0 -0.5 0">
          <inertial pos="0 -0.25 0" mass="0.375" diaginertia="0.0078125 0.05 0.0578096"/>
          <joint name="flap3" stiffness="110610" damping="692.015" axis="-1 0 0"/>
          <joint name="twist3" stiffness="35834.8" damping="22.1075" axis="0 -1 0"/>
          <geom size="0.5 0.25 0.02" pos="0 -0.25 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
          <site name="node3" pos="0 -0.25 0"/>
          <body name="seg4" pos="0 -0.5 0">
            <inertial pos="0 -0.25 0" mass="0.375" diaginertia="0.0078125 0.05 0.0578096"/>
            <joint name="flap4" stiffness="76407.3" damping="478.031" axis="-1 0 0"/>
            <joint name="twist4" stiffness="21731.6" damping="13.4068" axis="0 -1 0"/>
            <geom size="0.5 0.25 0.02" pos="0 -0.25 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
            <site name="node4" pos="0 -0.25 0"/>
            <body name="seg5" pos="0 -0.5 0">
              <inertial pos="0 -0.25 0" mass="0.375" diaginertia="0.0078125 0.05 0.0578096"/>
              <joint name="flap5" stiffness="72000" damping="450.457" axis="-1 0 0"/>
              <joint name="twist5" stiffness="20000" damping="12.3385" axis="0 -1 0"/>
              <geom size="0.5 0.25 0.02" pos="0 -0.25 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
              <site name="node5" pos="0 -0.25 0"/>
              <body name="seg6" pos="0 -0.5 0">
                <inertial pos="0 -0.25 0" mass="0.375" diaginertia="0.0078125 0.05 0.0578096"/>
                <joint name="flap6" stiffness="72000" damping="450.457" axis="-1 0 0"/>
                <joint name="twist6" stiffness="20000" damping="12.3385" axis="0 -1 0"/>
                <geom size="0.5 0.25 0.02" pos="0 -0.25 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                <site name="node6" pos="0 -0.25 0"/>
                <body name="seg7" pos="0 -0.5 0">
                  <inertial pos="0 -0.25 0" mass="0.375" diaginertia="0.0078125 0.05 0.0578096"/>
                  <joint name="flap7" stiffness="72000" damping="450.457" axis="-1 0 0"/>
                  <joint name="twist7" stiffness="20000" damping="12.3385" axis="0 -1 0"/>
                  <geom size="0.5 0.25 0.02" pos="0 -0.25 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                  <site name="node7" pos="0 -0.25 0"/>
                  <body name="seg8" pos="0 -0.5 0">
                    <inertial pos="0 -0.25 0" mass="0.375" diaginertia="0.0078125 0.05 0.0578096"/>
                    <joint name="flap8" stiffness="72000" damping="450.457" axis="-1 0 0"/>
                    <joint name="twist8" stiffness="20000" damping="12.3385" axis="0 -1 0"/>
                    <geom size="0.5 0.25 0.02" pos="0 -0.25 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                    <site name="node8" pos="0 -0.25 0"/>
                    <body name="seg9" pos="0 -0.5 0">
                      <inertial pos="0 -0.25 0" mass="0.375" diaginertia="0.0078125 0.05 0.0578096"/>
                      <joint name="flap9" stiffness="72000" damping="450.457" axis="-1 0 0"/>
                      <joint name="twist9" stiffness="20000" damping="12.3385" axis="0 -1 0"/>
                      <geom size="0.5 0.25 0.02" pos="0 -0.25 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                      <site name="node9" pos="0 -0.25 0"/>
                      <body name="seg10" pos="0 -0.5 0">
                        <inertial pos="0 -0.25 0" mass="0.375" diaginertia="0.0078125 0.05 0.0578096"/>
                        <joint name="flap10" stiffness="72000" damping="450.457" axis="-1 0 0"/>
                        <joint name="twist10" stiffness="20000" damping="12.3385" axis="0 -1 0"/>
                        <geom size="0.5 0.25 0.02" pos="0 -0.25 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                        <site name="node10" pos="0 -0.25 0"/>
                        <body name="seg11" pos="0 -0.5 0">
                          <inertial pos="0 -0.25 0" mass="0.375" diaginertia="0.0078125 0.05 0.0578096"/>
                          <joint name="flap11" stiffness="72000" damping="450.457" axis="-1 0 0"/>
                          <joint name="twist11" stiffness="20000" damping="12.3385" axis="0 -1 0"/>
                          <geom size="0.5 0.25 0.02" pos="0 -0.25 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                          <site name="node11" pos="0 -0.25 0"/>
                          <body name="seg12" pos="0 -0.5 0">
                            <inertial pos="0 -0.25 0" mass="0.375" diaginertia="0.0078125 0.05 0.0578096"/>
                            <joint name="flap12" stiffness="72000" damping="450.457" axis="-1 0 0"/>
                            <joint name="twist12" stiffness="20000" damping="12.3385" axis="0 -1 0"/>
                            <geom size="0.5 0.25 0.02" pos="0 -0.25 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                            <site name="node12" pos="0 -0.25 0"/>
                            <body name="seg13" pos="0 -0.5 0">
                              <inertial pos="0 -0.25 0" mass="0.375" diaginertia="0.0078125 0.05 0.0578096"/>
                              <joint name="flap13" stiffness="72000" damping="450.457" axis="-1 0 0"/>
                              <joint name="twist13" stiffness="20000" damping="12.3385" axis="0 -1 0"/>
                              <geom size="0.5 0.25 0.02" pos="0 -0.25 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                              <site name="node13" pos="0 -0.25 0"/>
                              <body name="seg14" pos="0 -0.5 0">
                                <inertial pos="0 -0.25 0" mass="0.375" diaginertia="0.0078125 0.05 0.0578096"/>
                                <joint name="flap14" stiffness="72000" damping="450.457" axis="-1 0 0"/>
                                <joint name="twist14" stiffness="20000" damping="12.3385" axis="0 -1 0"/>
                                <geom size="0.5 0.25 0.02" pos="0 -0.25 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                                <site name="node14" pos="0 -0.25 0"/>
                                <body name="seg15" pos="0 -0.5 0">
                                  <inertial pos="0 -0.25 0" mass="0.375" diaginertia="0.0078125 0.05 0.0578096"/>
                                  <joint name="flap15" stiffness="72000" damping="450.457" axis="-1 0 0"/>
                                  <joint name="twist15" stiffness="20000" damping="12.3385" axis="0 -1 0"/>
                                  <geom size="0.5 0.25 0.02" pos="0 -0.25 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                                  <site name="node15" pos="0 -0.25 0"/>
                                  <body name="seg16" pos="0 -0.5 0">
                                    <inertial pos="0 -0.25 0" mass="0.375" diaginertia="0.0078125 0.05 0.0578096"/>
                                    <joint name="flap16" stiffness="72000" damping="450.457" axis="-1 0 0"/>
                                    <joint name="twist16" stiffness="20000" damping="12.3385" axis="0 -1 0"/>
                                    <geom size="0.5 0.25 0.02" pos="0 -0.25 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                                    <site name="node16" pos="0 -0.25 0"/>
                                    <body name="seg17" pos="0 -0.5 0">
                                      <inertial pos="0 -0.25 0" mass="0.375" diaginertia="0.0078125 0.05 0.0578096"/>
                                      <joint name="flap17" stiffness="72000" damping="450.457" axis="-1 0 0"/>
                                      <joint name="twist17" stiffness="20000" damping="12.3385" axis="0 -1 0"/>
                                      <geom size="0.5 0.25 0.02" pos="0 -0.25 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                                      <site name="node17" pos="0 -0.25 0"/>
                                      <body name="seg18" pos="0 -0.5 0">
                                        <inertial pos="0 -0.25 0" mass="0.375" diaginertia="0.0078125 0.05 0.0578096"/>
                                        <joint name="flap18" stiffness="72000" damping="450.457" axis="-1 0 0"/>
                                        <joint name="twist18" stiffness="20000" damping="12.3385" axis="0 -1 0"/>
                                        <geom size="0.5 0.25 0.02" pos="0 -0.25 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                                        <site name="node18" pos="0 -0.25 0"/>
                                        <body name="seg19" pos="0 -0.5 0">
                                          <inertial pos="0 -0.25 0" mass="0.375" diaginertia="0.0078125 0.05 0.0578096"/>
                                          <joint name="flap19" stiffness="72000" damping="450.457" axis="-1 0 0"/>
                                          <joint name="twist19" stiffness="20000" damping="12.3385" axis="0 -1 0"/>
                                          <geom size="0.5 0.25 0.02" pos="0 -0.25 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                                          <site name="node19" pos="0 -0.25 0"/>
                                          <body name="seg20" pos="0 -0.5 0">
                                            <inertial pos="0 -0.25 0" mass="0.375" diaginertia="0.0078125 0.05 0.0578096"/>
                                            <joint name="flap20" stiffness="72000" damping="450.457" axis="-1 0 0"/>
                                            <joint name="twist20" stiffness="20000" damping="12.3385" axis="0 -1 0"/>
                                            <geom size="0.5 0.25 0.02" pos="0 -0.25 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                                            <site name="node20" pos="0 -0.25 0"/>
                                            <body name="seg21" pos="0 -0.5 0">
                                              <inertial pos="0 -0.25 0" mass="0.375" diaginertia="0.0078125 0.05 0.0578096"/>
                                              <joint name="flap21" stiffness="72000" damping="450.457" axis="-1 0 0"/>
                                              <joint name="twist21" stiffness="20000" damping="12.3385" axis="0 -1 0"/>
                                              <geom size="0.5 0.25 0.02" pos="0 -0.25 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                                              <site name="node21" pos="0 -0.25 0"/>
                                              <body name="seg22" pos="0 -0.5 0">
                                                <inertial pos="0 -0.25 0" mass="0.375" diaginertia="0.0078125 0.05 0.0578096"/>
                                                <joint name="flap22" stiffness="72000" damping="450.457" axis="-1 0 0"/>
                                                <joint name="twist22" stiffness="20000" damping="12.3385" axis="0 -1 0"/>
                                                <geom size="0.5 0.25 0.02" pos="0 -0.25 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                                                <site name="node22" pos="0 -0.25 0"/>
                                                <body name="seg23" pos="0 -0.5 0">
                                                  <inertial pos="0 -0.25 0" mass="0.375" diaginertia="0.0078125 0.05 0.0578096"/>
                                                  <joint name="flap23" stiffness="72000" damping="450.457" axis="-1 0 0"/>
                                                  <joint name="twist23" stiffness="20000" damping="12.3385" axis="0 -1 0"/>
                                                  <geom size="0.5 0.25 0.02" pos="0 -0.25 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                                                  <site name="node23" pos="0 -0.25 0"/>
                                                  <body name="seg24" pos="0 -0.5 0">
                                                    <inertial pos="0 -0.25 0" mass="0.375" diaginertia="0.0078125 0.05 0.0578096"/>
                                                    <joint name="flap24" stiffness="72000" damping="450.457" axis="-1 0 0"/>
                                                    <joint name="twist24" stiffness="20000" damping="12.3385" axis="0 -1 0"/>
                                                    <geom size="0.5 0.25 0.02" pos="0 -0.25 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                                                    <site name="node24" pos="0 -0.25 0"/>
                                                    <body name="seg25" pos="0 -0.5 0">
                                                      <inertial pos="0 -0.25 0" mass="0.375" diaginertia="0.0078125 0.05 0.0578096"/>
                                                      <joint name="flap25" stiffness="72000" damping="450.457" axis="-1 0 0"/>
                                                      <joint name="twist25" stiffness="20000" damping="12.3385" axis="0 -1 0"/>
                                                      <geom size="0.5 0.25 0.02" pos="0 -0.25 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                                                      <site name="node25" pos="0 -0.25 0"/>
                                                      <body name="seg26" pos="0 -0.5 0">
                                                        <inertial pos="0 -0.25 0" mass="0.375" diaginertia="0.0078125 0.05 0.0578096"/>
                                                        <joint name="flap26" stiffness="72000" damping="450.457" axis="-1 0 0"/>
                                                        <joint name="twist26" stiffness="20000" damping="12.3385" axis="0 -1 0"/>
                                                        <geom size="0.5 0.25 0.02" pos="0 -0.25 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                                                        <site name="node26" pos="0 -0.25 0"/>
                                                        <body name="seg27" pos="0 -0.5 0">
                                                          <inertial pos="0 -0.25 0" mass="0.375" diaginertia="0.0078125 0.05 0.0578096"/>
                                                          <joint name="flap27" stiffness="72000" damping="450.457" axis="-1 0 0"/>
                                                          <joint name="twist27" stiffness="20000" damping="12.3385" axis="0 -1 0"/>
                                                          <geom size="0.5 0.25 0.02" pos="0 -0.25 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                                                          <site name="node27" pos="0 -0.25 0"/>
                                                          <body name="seg28" pos="0 -0.5 0">
                                                            <inertial pos="0 -0.25 0" mass="0.375" diaginertia="0.0078125 0.05 0.0578096"/>
                                                            <joint name="flap28" stiffness="72000" damping="450.457" axis="-1 0 0"/>
                                                            <joint name="twist28" stiffness="20000" damping="12.3385" axis="0 -1 0"/>
                                                            <geom size="0.5 0.25 0.02" pos="0 -0.25 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                                                            <site name="node28" pos="0 -0.25 0"/>
                                                            <body name="seg29" pos="0 -0.5 0">
                                                              <inertial pos="0 -0.25 0" mass="0.375" diaginertia="0.0078125 0.05 0.0578096"/>
                                                              <joint name="flap29" stiffness="72000" damping="450.457" axis="-1 0 0"/>
                                                              <joint name="twist29" stiffness="20000" damping="12.3385" axis="0 -1 0"/>
                                                              <geom size="0.5 0.25 0.02" pos="0 -0.25 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                                                              <site name="node29" pos="0 -0.25 0"/>
                                                              <body name="seg30" pos="0 -0.5 0">
                                                                <inertial pos="0 -0.25 0" mass="0.375" diaginertia="0.0078125 0.05 0.0578096"/>
                                                                <joint name="flap30" stiffness="72000" damping="450.457" axis="-1 0 0"/>
                                                                <joint name="twist30" stiffness="20000" damping="12.3385" axis="0 -1 0"/>
                                                                <geom size="0.5 0.25 0.02" pos="0 -0.25 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                                                                <site name="node30" pos="0 -0.25 0"/>
                                                                <body name="seg31" pos="0 -0.5 0">
                                                                  <inertial pos="0 -0.25 0" mass="0.375" diaginertia="0.0078125 0.05 0.0578096"/>
                                                                  <joint name="flap31" stiffness="72000" damping="450.457" axis="-1 0 0"/>
                                                                  <joint name="twist31" stiffness="20000" damping="12.3385" axis="0 -1 0"/>
                                                                  <geom size="0.5 0.25 0.02" pos="0 -0.25 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                                                                  <site name="node31" pos="0 -0.25 0"/>
                                                                  <body name="seg32" pos="0 -0.5 0">
                                                                    <inertial pos="0 -0.125 0" mass="0.1875" diaginertia="0.000976562 0.025 0.0259753"/>
                                                                    <joint name="flap32" stiffness="72000" damping="450.457" axis="-1 0 0"/>
                                                                    <joint name="twist32" stiffness="20000" damping="12.3385" axis="0 -1 0"/>
                                                                    <geom size="0.5 0.125 0.02" pos="0 -0.125 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                                                                    <site name="node32" pos="0 -0.25 0"/>
                                                                    <site name="tip" pos="0 -0.25 0"/>
                                                                  </body>
                                                                </body>
                                                              </body>
                                                            </body>
                                                          </body>
                                                        </body>
                                                      </body>
                                                    </body>
                                                  </body>
                                                </body>
                                              </body>
                                            </body>
                                          </body>
                                        </body>
                                      </body>
                                    </body>
                                  </body>
                                </body>
                              </body>
                            </body>
                          </body>
                        </body>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <tendon>
    <fixed name="patch1" springlength="0">
      <joint joint="flap1" coef="-0.902737"/>
      <joint joint="twist1" coef="-0.430193"/>
      <joint joint="flap2" coef="-0.180547"/>
      <joint joint="twist2" coef="-0.0860386"/>
    </fixed>
    <fixed name="patch2" springlength="0">
      <joint joint="flap1" coef="-0.688362"/>
      <joint joint="twist1" coef="-0.322052"/>
      <joint joint="flap2" coef="-0.361095"/>
      <joint joint="twist2" coef="-0.172077"/>
    </fixed>
    <fixed name="patch3" springlength="0">
      <joint joint="flap1" coef="-0.493915"/>
      <joint joint="twist1" coef="-0.22761"/>
      <joint joint="flap2" coef="-0.541642"/>
      <joint joint="twist2" coef="-0.258116"/>
    </fixed>
    <fixed name="patch4" springlength="0">
      <joint joint="flap1" coef="-0.316007"/>
      <joint joint="twist1" coef="-0.143787"/>
      <joint joint="flap2" coef="-0.72219"/>
      <joint joint="twist2" coef="-0.344154"/>
    </fixed>
    <fixed name="patch5" springlength="0">
      <joint joint="flap1" coef="-0.152044"/>
      <joint joint="twist1" coef="-0.0684351"/>
      <joint joint="flap2" coef="-0.902737"/>
      <joint joint="twist2" coef="-0.430193"/>
    </fixed>
    <fixed name="patch6" springlength="0">
      <joint joint="flap2" coef="-0.902737"/>
      <joint joint="twist2" coef="-0.430193"/>
      <joint joint="flap3" coef="-0.164594"/>
      <joint joint="twist3" coef="-0.0763942"/>
    </fixed>
    <fixed name="patch7" springlength="0">
      <joint joint="flap2" coef="-0.72219"/>
      <joint joint="twist2" coef="-0.344154"/>
      <joint joint="flap3" coef="-0.329188"/>
      <joint joint="twist3" coef="-0.152788"/>
    </fixed>
    <fixed name="patch8" springlength="0">
      <joint joint="flap2" coef="-0.541642"/>
      <joint joint="twist2" coef="-0.258116"/>
      <joint joint="flap3" coef="-0.505746"/>
      <joint joint="twist3" coef="-0.236195"/>
    </fixed>
    <fixed name="patch9" springlength="0">
      <joint joint="flap2" coef="-0.361095"/>
      <joint joint="twist2" coef="-0.172077"/>
      <joint joint="flap3" coef="-0.696145"/>
      <joint joint="twist3" coef="-0.328031"/>
    </fixed>
    <fixed name="patch10" springlength="0">
      <joint joint="flap2" coef="-0.180547"/>
      <joint joint="twist2" coef="-0.0860386"/>
      <joint joint="flap3" coef="-0.902737"/>
      <joint joint="twist3" coef="-0.430193"/>
    </fixed>
    <fixed name="patch11" springlength="0">
      <joint joint="flap3" coef="-0.902737"/>
      <joint joint="twist3" coef="-0.430193"/>
      <joint joint="flap4" coef="-0.155977"/>
      <joint joint="twist4" coef="-0.0698027"/>
    </fixed>
    <fixed name="patch12" springlength="0">
      <joint joint="flap3" coef="-0.738143"/>
      <joint joint="twist3" coef="-0.353799"/>
      <joint joint="flap4" coef="-0.327939"/>
      <joint joint="twist4" coef="-0.14973"/>
    </fixed>
    <fixed name="twist_sum" springlength="0">
      <joint joint="twist1" coef="1"/>
      <joint joint="twist2" coef="1"/>
      <joint joint="twist3" coef="1"/>
      <joint joint="twist4" coef="1"/>
      <joint joint="twist5" coef="1"/>
      <joint joint="twist6" coef="1"/>
      <joint joint="twist7" coef="1"/>
      <joint joint="twist8" coef="1"/>
      <joint joint="twist9" coef="1"/>
      <joint joint="twist10" coef="1"/>
      <joint joint="twist11" coef="1"/>
      <joint joint="twist12" coef="1"/>
      <joint joint="twist13" coef="1"/>
      <joint joint="twist14" coef="1"/>
      <joint joint="twist15" coef="1"/>
      <joint joint="twist16" coef="1"/>
      <joint joint="twist17" coef="1"/>
      <joint joint="twist18" coef="1"/>
      <joint joint="twist19" coef="1"/>
      <joint joint="twist20" coef="1"/>
      <joint joint="twist21" coef="1"/>
      <joint joint="twist22" coef="1"/>
      <joint joint="twist23" coef="1"/>
      <joint joint="twist24" coef="1"/>
      <joint joint="twist25" coef="1"/>
      <joint joint="twist26" coef="1"/>
      <joint joint="twist27" coef="1"/>
      <joint joint="twist28" coef="1"/>
      <joint joint="twist29" coef="1"/>
      <joint joint="twist30" coef="1"/>
      <joint joint="twist31" coef="1"/>
      <joint joint="twist32" coef="1"/>
    </fixed>
    <fixed name="root_moment" springlength="0">
      <joint joint="flap1" coef="178598"/>
      <joint joint="flap2" coef="-151664"/>
      <joint joint="flap3" coef="41478.8"/>
    </fixed>
    <fixed name="root_torque" springlength="0">
      <joint joint="twist1" coef="55129.6"/>
      <joint joint="twist2" coef="-50448.5"/>
      <joint joint="twist3" coef="13438.1"/>
    </fixed>
    <fixed name="root_slope" springlength="0">
      <joint joint="flap1" coef="-381010"/>
      <joint joint="flap2" coef="727986"/>
      <joint joint="flap3" coef="-221220"/>
    </fixed>
  </tendon>

  <actuator>
    <general name="patch1" tendon="patch1" ctrlrange="-1500 1500" ctrllimited="true" gear="0.0122009"/>
    <general name="patch2" tendon="patch2" ctrlrange="-1500 1500" ctrllimited="true" gear="0.0122009"/>
    <general name="patch3" tendon="patch3" ctrlrange="-1500 1500" ctrllimited="true" gear="0.0122009"/>
    <general name="patch4" tendon="patch4" ctrlrange="-1500 1500" ctrllimited="true" gear="0.0122009"/>
    <general name="patch5" tendon="patch5" ctrlrange="-1500 1500" ctrllimited="true" gear="0.0122009"/>
    <general name="patch6" tendon="patch6" ctrlrange="-1500 1500" ctrllimited="true" gear="0.0122009"/>
    <general name="patch7" tendon="patch7" ctrlrange="-1500 1500" ctrllimited="true" gear="0.0122009"/>
    <general name="patch8" tendon="patch8" ctrlrange="-1500 1500" ctrllimited="true" gear="0.0122009"/>
    <general name="patch9" tendon="patch9" ctrlrange="-1500 1500" ctrllimited="true" gear="0.0122009"/>
    <general name="patch10" tendon="patch10" ctrlrange="-1500 1500" ctrllimited="true" gear="0.0122009"/>
    <general name="patch11" tendon="patch11" ctrlrange="-1500 1500" ctrllimited="true" gear="0.0122009"/>
    <general name="patch12" tendon="patch12" ctrlrange="-1500 1500" ctrllimited="true" gear="0.0122009"/>
    <general name="F_tip" site="tip" ctrllimited="false" gear="0 0 1"/>
    <general name="T_tip" site="tip" ctrllimited="false" gear="0 0 0 0 -1"/>
  </actuator>

  <sensor>
    <framepos objtype="site" objname="tip" name="tip_w"/>

    <tendonpos tendon="twist_sum" name="tip_theta"/>

    <tendonpos tendon="root_moment" name="root_M"/>

    <tendonpos tendon="root_torque" name="root_T"/>

    <tendonpos tendon="patch1" name="s1"/>

    <tendonpos tendon="patch2" name="s2"/>

    <tendonpos tendon="patch3" name="s3"/>

    <tendonpos tendon="patch4" name="s4"/>

    <tendonpos tendon="patch5" name="s5"/>

    <tendonpos tendon="patch6" name="s6"/>

    <tendonpos tendon="patch7" name="s7"/>

    <tendonpos tendon="patch8" name="s8"/>

    <tendonpos tendon="patch9" name="s9"/>

    <tendonpos tendon="patch10" name="s10"/>

    <tendonpos tendon="patch11" name="s11"/>

    <tendonpos tendon="patch12" name="s12"/>

    <tendonvel tendon="patch1" name="sdot1"/>

    <tendonvel tendon="patch2" name="sdot2"/>

    <tendonvel tendon="patch3" name="sdot3"/>

    <tendonvel tendon="patch4" name="sdot4"/>

    <tendonvel tendon="patch5" name="sdot5"/>

    <tendonvel tendon="patch6" name="sdot6"/>

    <tendonvel tendon="patch7" name="sdot7"/>

    <tendonvel tendon="patch8" name="sdot8"/>

    <tendonvel tendon="patch9" name="sdot9"/>

    <tendonvel tendon="patch10" name="sdot10"/>

    <tendonvel tendon="patch11" name="sdot11"/>

    <tendonvel tendon="patch12" name="sdot12"/>
    <framequat objtype="site" objname="tip" name="tip_quat"/>

    <tendonpos tendon="root_slope" name="root_slope"/>

    <tendonvel tendon="root_moment" name="root_Mdot"/>

    <tendonvel tendon="root_torque" name="root_Tdot"/>

    <tendonvel tendon="root_slope" name="root_slope_dot"/>

    <actuatorfrc actuator="patch1" name="u1"/>

    <actuatorfrc actuator="patch2" name="u2"/>

    <actuatorfrc actuator="patch3" name="u3"/>

    <actuatorfrc actuator="patch4" name="u4"/>

    <actuatorfrc actuator="patch5" name="u5"/>

    <actuatorfrc actuator="patch6" name="u6"/>

    <actuatorfrc actuator="patch7" name="u7"/>

    <actuatorfrc actuator="patch8" name="u8"/>

    <actuatorfrc actuator="patch9" name="u9"/>

    <actuatorfrc actuator="patch10" name="u10"/>

    <actuatorfrc actuator="patch11" name="u11"/>

    <actuatorfrc actuator="patch12" name="u12"/>
  </sensor>
</mujoco>
