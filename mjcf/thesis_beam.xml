<mujoco model="thesis_beam">
  <compiler angle="radian"/>

  <option timestep="5e-07" gravity="0 0 0"/>

  <worldbody>
    <site name="root"/>
    <body name="seg1" pos="0 -0.003125 0">
      <inertial pos="0 -0.003125 0" mass="0.0096873" diaginertia="3.15342e-08 1.31182e-06 1.34329e-06"/>
      <joint name="flap1" stiffness="27179.9" damping="0.590724" axis="-1 0 0"/>
      <joint name="twist1" stiffness="25995.9" damping="0.0752403" axis="0 -1 0"/>
      <geom size="0.02 0.003125 0.0025" pos="0 -0.003125 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
      <site name="node1" pos="0 -0.003125 0"/>
      <body name="seg2" pos="0 -0.00625 0">
        <inertial pos="0 -0.003125 0" mass="0.0096873" diaginertia="3.15342e-08 1.31182e-06 1.34329e-06"/>
        <joint name="flap2" stiffness="27179.9" damping="0.590724" axis="-1 0 0"/>
        <joint name="twist2" stiffness="25995.9" damping="0.0752403" axis="0 -1 0"/>
        <geom size="0.02 0.003125 0.0025" pos="0 -0.003125 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
        <site name="node2" pos="0 -0.003125 0"/>
        <body name="seg3" pos="0 -0.00625 0">
          <inertial pos="0 -0.003125 0" mass="0.0096873" diaginertia="3.15342e-08 1.31182e-06 1.34329e-06"/>
          <joint name="flap3" stiffness="27179.9" damping="0.590724" axis="-1 0 0"/>
          <joint name="twist3" stiffness="25995.9" damping="0.0752403" axis="0 -1 0"/>
          <geom size="0.02 0.003125 0.0025" pos="0 -0.003125 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
          <site name="node3" pos="0 -0.003125 0"/>
          <body name="seg4" pos="0 -0.00625 0">
            <inertial pos="0 -0.003125 0" mass="0.0096873" diaginertia="3.15342e-08 1.31182e-06 1.34329e-06"/>
            <joint name="flap4" stiffness="27179.9" damping="0.590724" axis="-1 0 0"/>
            <joint name="twist4" stiffness="25995.9" damping="0.0752403" axis="0 -1 0"/>
            <geom size="0.02 0.003125 0.0025" pos="0 -0.003125 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
            <site name="node4" pos="0 -0.003125 0"/>
            <body name="seg5" pos="0 -0.00625 0">
              <inertial pos="0 -0.003125 0" mass="0.0096873" diaginertia="3.15342e-08 1.31182e-06 1.34329e-06"/>
              <joint name="flap5" stiffness="27179.9" damping="0.590724" axis="-1 0 0"/>
              <joint name="twist5" stiffness="25995.9" damping="0.0752403" axis="0 -1 0"/>
              <geom size="0.02 0.003125 0.0025" pos="0 -0.003125 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
              <site name="node5" pos="0 -0.003125 0"/>
              <body name="seg6" pos="0 -0.00625 0">
                <inertial pos="0 -0.003125 0" mass="0.0096873" diaginertia="3.15342e-08 1.31182e-06 1.34329e-06"/>
                <joint name="flap6" stiffness="27179.9" damping="0.590724" axis="-1 0 0"/>
                <joint name="twist6" stiffness="25995.9" damping="0.0752403" axis="0 -1 0"/>
                <geom size="0.02 0.003125 0.0025" pos="0 -0.003125 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                <site name="node6" pos="0 -0.003125 0"/>
                <body name="seg7" pos="0 -0.00625 0">
                  <inertial pos="0 -0.003125 0" mass="0.0096873" diaginertia="3.15342e-08 1.31182e-06 1.34329e-06"/>
                  <joint name="flap7" stiffness="27179.9" damping="0.590724" axis="-1 0 0"/>
                  <joint name="twist7" stiffness="25995.9" damping="0.0752403" axis="0 -1 0"/>
                  <geom size="0.02 0.003125 0.0025" pos="0 -0.003125 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                  <site name="node7" pos="0 -0.003125 0"/>
                  <body name="seg8" pos="0 -0.00625 0">
                    <inertial pos="0 -0.003125 0" mass="0.0096873" diaginertia="3.15342e-08 1.31182e-06 1.34329e-06"/>
                    <joint name="flap8" stiffness="27179.9" damping="0.590724" axis="-1 0 0"/>
                    <joint name="twist8" stiffness="25995.9" damping="0.0752403" axis="0 -1 0"/>
                    <geom size="0.02 0.003125 0.0025" pos="0 -0.003125 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                    <site name="node8" pos="0 -0.003125 0"/>
                    <body name="seg9" pos="0 -0.00625 0">
                      <inertial pos="0 -0.003125 0" mass="0.0096873" diaginertia="3.15342e-08 1.31182e-06 1.34329e-06"/>
                      <joint name="flap9" stiffness="27179.9" damping="0.590724" axis="-1 0 0"/>
                      <joint name="twist9" stiffness="25995.9" damping="0.0752403" axis="0 -1 0"/>
                      <geom size="0.02 0.003125 0.0025" pos="0 -0.003125 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                      <site name="node9" pos="0 -0.003125 0"/>
                      <body name="seg10" pos="0 -0.00625 0">
                        <inertial pos="0 -0.003125 0" mass="0.0096873" diaginertia="3.15342e-08 1.31182e-06 1.34329e-06"/>
                        <joint name="flap10" stiffness="27179.9" damping="0.590724" axis="-1 0 0"/>
                        <joint name="twist10" stiffness="25995.9" damping="0.0752403" axis="0 -1 0"/>
                        <geom size="0.02 0.003125 0.0025" pos="0 -0.003125 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                        <site name="node10" pos="0 -0.003125 0"/>
                        <body name="seg11" pos="0 -0.00625 0">
                          <inertial pos="0 -0.003125 0" mass="0.0096873" diaginertia="3.15342e-08 1.31182e-06 1.34329e-06"/>
                          <joint name="flap11" stiffness="27179.9" damping="0.590724" axis="-1 0 0"/>
                          <joint name="twist11" stiffness="25995.9" damping="0.0752403" axis="0 -1 0"/>
                          <geom size="0.02 0.003125 0.0025" pos="0 -0.003125 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                          <site name="node11" pos="0 -0.003125 0"/>
                          <body name="seg12" pos="0 -0.00625 0">
                            <inertial pos="0 -0.003125 0" mass="0.0096873" diaginertia="3.15342e-08 1.31182e-06 1.34329e-06"/>
                            <joint name="flap12" stiffness="27179.9" damping="0.590724" axis="-1 0 0"/>
                            <joint name="twist12" stiffness="25995.9" damping="0.0752403" axis="0 -1 0"/>
                            <geom size="0.02 0.003125 0.0025" pos="0 -0.003125 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                            <site name="node12" pos="0 -0.003125 0"/>
                            <body name="seg13" pos="0 -0.00625 0">
                              <inertial pos="0 -0.003125 0" mass="0.0096873" diaginertia="3.15342e-08 1.31182e-06 1.34329e-06"/>
                              <joint name="flap13" stiffness="27179.9" damping="0.590724" axis="-1 0 0"/>
                              <joint name="twist13" stiffness="25995.9" damping="0.0752403" axis="0 -1 0"/>
                              <geom size="0.02 0.003125 0.0025" pos="0 -0.003125 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                              <site name="node13" pos="0 -0.003125 0"/>
                              <body name="seg14" pos="0 -0.00625 0">
                                <inertial pos="0 -0.003125 0" mass="0.0096873" diaginertia="3.15342e-08 1.31182e-06 1.34329e-06"/>
                                <joint name="flap14" stiffness="27179.9" damping="0.590724" axis="-1 0 0"/>
                                <joint name="twist14" stiffness="25995.9" damping="0.0752403" axis="0 -1 0"/>
                                <geom size="0.02 0.003125 0.0025" pos="0 -0.003125 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                                <site name="node14" pos="0 -0.003125 0"/>
                                <body name="seg15" pos="0 -0.00625 0">
                                  <inertial pos="0 -0.003125 0" mass="0.0096873" diaginertia="3.15342e-08 1.31182e-06 1.34329e-06"/>
                                  <joint name="flap15" stiffness="27179.9" damping="0.590724" axis="-1 0 0"/>
                                  <joint name="twist15" stiffness="25995.9" damping="0.0752403" axis="0 -1 0"/>
                                  <geom size="0.02 0.003125 0.0025" pos="0 -0.003125 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                                  <site name="node15" pos="0 -0.003125 0"/>
                                  <body name="seg16" pos="0 -0.00625 0">
                                    <inertial pos="0 -0.003125 0" mass="0.0096873" diaginertia="3.15342e-08 1.31182e-06 1.34329e-06"/>
                                    <joint name="flap16" stiffness="27179.9" damping="0.590724" axis="-1 0 0"/>
                                    <joint name="twist16" stiffness="25995.9" damping="0.0752403" axis="0 -1 0"/>
                                    <geom size="0.02 0.003125 0.0025" pos="0 -0.003125 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                                    <site name="node16" pos="0 -0.003125 0"/>
                                    <body name="seg17" pos="0 -0.00625 0">
                                      <inertial pos="0 -0.003125 0" mass="0.0096873" diaginertia="3.15342e-08 1.31182e-06 1.34329e-06"/>
                                      <joint name="flap17" stiffness="27179.9" damping="0.590724" axis="-1 0 0"/>
                                      <joint name="twist17" stiffness="25995.9" damping="0.0752403" axis="0 -1 0"/>
                                      <geom size="0.02 0.003125 0.0025" pos="0 -0.003125 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                                      <site name="node17" pos="0 -0.003125 0"/>
                                      <body name="seg18" pos="0 -0.00625 0">
                                        <inertial pos="0 -0.003125 0" mass="0.0096873" diaginertia="3.15342e-08 1.31182e-06 1.34329e-06"/>
                                        <joint name="flap18" stiffness="27179.9" damping="0.590724" axis="-1 0 0"/>
                                        <joint name="twist18" stiffness="25995.9" damping="0.0752403" axis="0 -1 0"/>
                                        <geom size="0.02 0.003125 0.0025" pos="0 -0.003125 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                                        <site name="node18" pos="0 -0.003125 0"/>
                                        <body name="seg19" pos="0 -0.00625 0">
                                          <inertial pos="0 -0.003125 0" mass="0.0096873" diaginertia="3.15342e-08 1.31182e-06 1.34329e-06"/>
                                          <joint name="flap19" stiffness="27179.9" damping="0.590724" axis="-1 0 0"/>
                                          <joint name="twist19" stiffness="25995.9" damping="0.0752403" axis="0 -1 0"/>
                                          <geom size="0.02 0.003125 0.0025" pos="0 -0.003125 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                                          <site name="node19" pos="0 -0.003125 0"/>
                                          <body name="seg20" pos="0 -0.00625 0">
                                            <inertial pos="0 -0.003125 0" mass="0.0096873" diaginertia="3.15342e-08 1.31182e-06 1.34329e-06"/>
                                            <joint name="flap20" stiffness="27179.9" damping="0.590724" axis="-1 0 0"/>
                                            <joint name="twist20" stiffness="25995.9" damping="0.0752403" axis="0 -1 0"/>
                                            <geom size="0.02 0.003125 0.0025" pos="0 -0.003125 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                                            <site name="node20" pos="0 -0.003125 0"/>
                                            <body name="seg21" pos="0 -0.00625 0">
                                              <inertial pos="0 -0.003125 0" mass="0.0096873" diaginertia="3.15342e-08 1.31182e-06 1.34329e-06"/>
                                              <joint name="flap21" stiffness="27179.9" damping="0.590724" axis="-1 0 0"/>
                                              <joint name="twist21" stiffness="25995.9" damping="0.0752403" axis="0 -1 0"/>
                                              <geom size="0.02 0.003125 0.0025" pos="0 -0.003125 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                                              <site name="node21" pos="0 -0.003125 0"/>
                                              <body name="seg22" pos="0 -0.00625 0">
                                                <inertial pos="0 -0.003125 0" mass="0.0096873" diaginertia="3.15342e-08 1.31182e-06 1.34329e-06"/>
                                                <joint name="flap22" stiffness="27179.9" damping="0.590724" axis="-1 0 0"/>
                                                <joint name="twist22" stiffness="25995.9" damping="0.0752403" axis="0 -1 0"/>
                                                <geom size="0.02 0.003125 0.0025" pos="0 -0.003125 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                                                <site name="node22" pos="0 -0.003125 0"/>
                                                <body name="seg23" pos="0 -0.00625 0">
                                                  <inertial pos="0 -0.003125 0" mass="0.0096873" diaginertia="3.15342e-08 1.31182e-06 1.34329e-06"/>
                                                  <joint name="flap23" stiffness="27179.9" damping="0.590724" axis="-1 0 0"/>
                                                  <joint name="twist23" stiffness="25995.9" damping="0.0752403" axis="0 -1 0"/>
                                                  <geom size="0.02 0.003125 0.0025" pos="0 -0.003125 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                                                  <site name="node23" pos="0 -0.003125 0"/>
                                                  <body name="seg24" pos="0 -0.00625 0">
                                                    <inertial pos="0 -0.003125 0" mass="0.0096873" diaginertia="3.15342e-08 1.31182e-06 1.34329e-06"/>
                                                    <joint name="flap24" stiffness="27179.9" damping="0.590724" axis="-1 0 0"/>
                                                    <joint name="twist24" stiffness="25995.9" damping="0.0752403" axis="0 -1 0"/>
                                                    <geom size="0.02 0.003125 0.0025" pos="0 -0.003125 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                                                    <site name="node24" pos="0 -0.003125 0"/>
                                                    <body name="seg25" pos="0 -0.00625 0">
                                                      <inertial pos="0 -0.003125 0" mass="0.0096873" diaginertia="3.15342e-08 1.31182e-06 1.34329e-06"/>
                                                      <joint name="flap25" stiffness="27179.9" damping="0.590724" axis="-1 0 0"/>
                                                      <joint name="twist25" stiffness="25995.9" damping="0.0752403" axis="0 -1 0"/>
                                                      <geom size="0.02 0.003125 0.0025" pos="0 -0.003125 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                                                      <site name="node25" pos="0 -0.003125 0"/>
                                                      <body name="seg26" pos="0 -0.00625 0">
                                                        <inertial pos="0 -0.003125 0" mass="0.0096873" diaginertia="3.15342e-08 1.31182e-06 1.34329e-06"/>
                                                        <joint name="flap26" stiffness="27179.9" damping="0.590724" axis="-1 0 0"/>
                                                        <joint name="twist26" stiffness="25995.9" damping="0.0752403" axis="0 -1 0"/>
                                                        <geom size="0.02 0.003125 0.0025" pos="0 -0.003125 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                                                        <site name="node26" pos="0 -0.003125 0"/>
                                                        <body name="seg27" pos="0 -0.00625 0">
                                                          <inertial pos="0 -0.003125 0" mass="0.0096873" diaginertia="3.15342e-08 1.31182e-06 1.34329e-06"/>
                                                          <joint name="flap27" stiffness="27179.9" damping="0.590724" axis="-1 0 0"/>
                                                          <joint name="twist27" stiffness="25995.9" damping="0.0752403" axis="0 -1 0"/>
                                                          <geom size="0.02 0.003125 0.0025" pos="0 -0.003125 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                                                          <site name="node27" pos="0 -0.003125 0"/>
                                                          <body name="seg28" pos="0 -0.00625 0">
                                                            <inertial pos="0 -0.003125 0" mass="0.0096873" diaginertia="3.15342e-08 1.31182e-06 1.34329e-06"/>
                                                            <joint name="flap28" stiffness="27179.9" damping="0.590724" axis="-1 0 0"/>
                                                            <joint name="twist28" stiffness="25995.9" damping="0.0752403" axis="0 -1 0"/>
                                                            <geom size="0.02 0.003125 0.0025" pos="0 -0.003125 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                                                            <site name="node28" pos="0 -0.003125 0"/>
                                                            <body name="seg29" pos="0 -0.00625 0">
                                                              <inertial pos="0 -0.003125 0" mass="0.0096873" diaginertia="3.15342e-08 1.31182e-06 1.34329e-06"/>
                                                              <joint name="flap29" stiffness="27179.9" damping="0.590724" axis="-1 0 0"/>
                                                              <joint name="twist29" stiffness="25995.9" damping="0.0752403" axis="0 -1 0"/>
                                                              <geom size="0.02 0.003125 0.0025" pos="0 -0.003125 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                                                              <site name="node29" pos="0 -0.003125 0"/>
                                                              <body name="seg30" pos="0 -0.00625 0">
                                                                <inertial pos="0 -0.003125 0" mass="0.0096873" diaginertia="3.15342e-08 1.31182e-06 1.34329e-06"/>
                                                                <joint name="flap30" stiffness="27179.9" damping="0.590724" axis="-1 0 0"/>
                                                                <joint name="twist30" stiffness="25995.9" damping="0.0752403" axis="0 -1 0"/>
                                                                <geom size="0.02 0.003125 0.0025" pos="0 -0.003125 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                                                                <site name="node30" pos="0 -0.003125 0"/>
                                                                <body name="seg31" pos="0 -0.00625 0">
                                                                  <inertial pos="0 -0.003125 0" mass="0.0096873" diaginertia="3.15342e-08 1.31182e-06 1.34329e-06"/>
                                                                  <joint name="flap31" stiffness="27179.9" damping="0.590724" axis="-1 0 0"/>
                                                                  <joint name="twist31" stiffness="25995.9" damping="0.0752403" axis="0 -1 0"/>
                                                                  <geom size="0.02 0.003125 0.0025" pos="0 -0.003125 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                                                                  <site name="node31" pos="0 -0.003125 0"/>
                                                                  <body name="seg32" pos="0 -0.00625 0">
                                                                    <inertial pos="0 -0.0015625 0" mass="0.00484365" diaginertia="3.94177e-09 6.55911e-07 6.5982e-07"/>
                                                                    <joint name="flap32" stiffness="24952.3" damping="0.542311" axis="-1 0 0"/>
                                                                    <joint name="twist32" stiffness="25116.1" damping="0.0726938" axis="0 -1 0"/>
                                                                    <geom size="0.02 0.0015625 0.0025" pos="0 -0.0015625 0" type="box" contype="0" conaffinity="0" rgba="0.55 0.65 0.8 1" mass="0"/>
                                                                    <site name="node32" pos="0 -0.003125 0"/>
                                                                    <site name="tip" pos="0 -0.003125 0"/>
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
      <joint joint="flap1" coef="-0.984866"/>
      <joint joint="twist1" coef="-0.173319"/>
      <joint joint="flap2" coef="-0.984866"/>
      <joint joint="twist2" coef="-0.173319"/>
      <joint joint="flap3" coef="-0.984866"/>
      <joint joint="twist3" coef="-0.173319"/>
      <joint joint="flap4" coef="-0.984866"/>
      <joint joint="twist4" coef="-0.173319"/>
      <joint joint="flap5" coef="-0.984866"/>
      <joint joint="twist5" coef="-0.173319"/>
      <joint joint="flap6" coef="-0.984866"/>
      <joint joint="twist6" coef="-0.173319"/>
      <joint joint="flap7" coef="-0.984866"/>
      <joint joint="twist7" coef="-0.173319"/>
      <joint joint="flap8" coef="-0.984866"/>
      <joint joint="twist8" coef="-0.173319"/>
      <joint joint="flap9" coef="-0.984866"/>
      <joint joint="twist9" coef="-0.173319"/>
      <joint joint="flap10" coef="-0.984866"/>
      <joint joint="twist10" coef="-0.173319"/>
      <joint joint="flap11" coef="-0.984866"/>
      <joint joint="twist11" coef="-0.173319"/>
      <joint joint="flap12" coef="-0.984866"/>
      <joint joint="twist12" coef="-0.173319"/>
      <joint joint="flap13" coef="-0.984866"/>
      <joint joint="twist13" coef="-0.173319"/>
      <joint joint="flap14" coef="-0.984866"/>
      <joint joint="twist14" coef="-0.173319"/>
      <joint joint="flap15" coef="-0.984866"/>
      <joint joint="twist15" coef="-0.173319"/>
      <joint joint="flap16" coef="-0.984866"/>
      <joint joint="twist16" coef="-0.173319"/>
      <joint joint="flap17" coef="-0.984866"/>
      <joint joint="twist17" coef="-0.173319"/>
      <joint joint="flap18" coef="-0.984866"/>
      <joint joint="twist18" coef="-0.173319"/>
      <joint joint="flap19" coef="-0.984866"/>
      <joint joint="twist19" coef="-0.173319"/>
      <joint joint="flap20" coef="-0.984866"/>
      <joint joint="twist20" coef="-0.173319"/>
      <joint joint="flap21" coef="-0.984866"/>
      <joint joint="twist21" coef="-0.173319"/>
      <joint joint="flap22" coef="-0.984866"/>
      <joint joint="twist22" coef="-0.173319"/>
      <joint joint="flap23" coef="-0.984866"/>
      <joint joint="twist23" coef="-0.173319"/>
      <joint joint="flap24" coef="-0.984866"/>
      <joint joint="twist24" coef="-0.173319"/>
      <joint joint="flap25" coef="-0.984866"/>
      <joint joint="twist25" coef="-0.173319"/>
      <joint joint="flap26" coef="-0.984866"/>
      <joint joint="twist26" coef="-0.173319"/>
      <joint joint="flap27" coef="-0.984866"/>
      <joint joint="twist27" coef="-0.173319"/>
      <joint joint="flap28" coef="-0.984866"/>
      <joint joint="twist28" coef="-0.173319"/>
      <joint joint="flap29" coef="-0.984866"/>
      <joint joint="twist29" coef="-0.173319"/>
      <joint joint="flap30" coef="-0.984866"/>
      <joint joint="twist30" coef="-0.173319"/>
      <joint joint="flap31" coef="-0.984866"/>
      <joint joint="twist31" coef="-0.173319"/>
      <joint joint="flap32" coef="-0.833706"/>
      <joint joint="twist32" coef="-0.154407"/>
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
      <joint joint="flap1" coef="50962.2"/>
      <joint joint="flap2" coef="-33974.8"/>
      <joint joint="flap3" coef="10192.4"/>
    </fixed>
    <fixed name="root_torque" springlength="0">
      <joint joint="twist1" coef="48742.4"/>
      <joint joint="twist2" coef="-32494.9"/>
      <joint joint="twist3" coef="9748.48"/>
    </fixed>
    <fixed name="root_slope" springlength="0">
      <joint joint="flap1" coef="-8.69756e+06"/>
      <joint joint="flap2" coef="1.30463e+07"/>
      <joint joint="flap3" coef="-4.34878e+06"/>
    </fixed>
  </tendon>

  <actuator>
    <general name="patch1" tendon="patch1" ctrlrange="-1800 1800" ctrllimited="true" gear="0.00135889"/>
    <general name="F_tip" site="tip" ctrllimited="false" gear="0 0 1"/>
    <general name="T_tip" site="tip" ctrllimited="false" gear="0 0 0 0 -1"/>
  </actuator>

  <sensor>
    <framepos objtype="site" objname="tip" name="tip_w"/>

    <tendonpos tendon="twist_sum" name="tip_theta"/>

    <tendonpos tendon="root_moment" name="root_M"/>

    <tendonpos tendon="root_torque" name="root_T"/>

    <tendonpos tendon="patch1" name="s1"/>

    <tendonvel tendon="patch1" name="sdot1"/>
    <framequat objtype="site" objname="tip" name="tip_quat"/>

    <tendonpos tendon="root_slope" name="root_slope"/>

    <tendonvel tendon="root_moment" name="root_Mdot"/>

    <tendonvel tendon="root_torque" name="root_Tdot"/>

    <tendonvel tendon="root_slope" name="root_slope_dot"/>

    <actuatorfrc actuator="patch1" name="u1"/>
  </sensor>
</mujoco>
