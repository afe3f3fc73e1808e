<?xml version='1.0' encoding='UTF-8'?>
<root>
 <tabbed_widget name="Main Window" parent="main_window">
  <Tab tab_name="sus" containers="1">
   <Container>
    <DockSplitter orientation="-" sizes="0.1667;0.1667;0.1667;0.1667;0.1667;0.1667" count="6">
     <DockArea name="specific force up at the CG">
      <plot mode="TimeSeries" style="Lines">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
       <curve name="/body/imu/linear_acceleration/z" color="#1f77b4"/>
      </plot>
     </DockArea>
     <DockArea name="pitch and roll">
      <plot mode="TimeSeries" style="Lines">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
       <curve name="/body/odometry/pose/pose/orientation/roll" color="#1f77b4"/>
       <curve name="/body/odometry/pose/pose/orientation/pitch" color="#ff7f0e"/>
      </plot>
     </DockArea>
     <DockArea name="currents applied">
      <plot mode="TimeSeries" style="Lines">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
       <curve name="/damper/applied/axle1_left/position" color="#1f77b4"/>
       <curve name="/damper/applied/axle1_right/position" color="#ff7f0e"/>
       <curve name="/damper/applied/axle2_left/position" color="#2ca02c"/>
       <curve name="/damper/applied/axle2_right/position" color="#d62728"/>
       <curve name="/damper/applied/axle3_left/position" color="#9467bd"/>
       <curve name="/damper/applied/axle3_right/position" color="#8c564b"/>
       <curve name="/damper/applied/axle4_left/position" color="#e377c2"/>
       <curve name="/damper/applied/axle4_right/position" color="#7f7f7f"/>
      </plot>
     </DockArea>
     <DockArea name="deflection">
      <plot mode="TimeSeries" style="Lines">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
       <curve name="/suspension/state/axle1_left/position" color="#1f77b4"/>
       <curve name="/suspension/state/axle1_right/position" color="#ff7f0e"/>
       <curve name="/suspension/state/axle2_left/position" color="#2ca02c"/>
       <curve name="/suspension/state/axle2_right/position" color="#d62728"/>
       <curve name="/suspension/state/axle3_left/position" color="#9467bd"/>
       <curve name="/suspension/state/axle3_right/position" color="#8c564b"/>
       <curve name="/suspension/state/axle4_left/position" color="#e377c2"/>
       <curve name="/suspension/state/axle4_right/position" color="#7f7f7f"/>
      </plot>
     </DockArea>
     <DockArea name="tyre force">
      <plot mode="TimeSeries" style="Lines">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
       <curve name="/wheel/state/axle1_left/effort" color="#1f77b4"/>
       <curve name="/wheel/state/axle1_right/effort" color="#ff7f0e"/>
       <curve name="/wheel/state/axle2_left/effort" color="#2ca02c"/>
       <curve name="/wheel/state/axle2_right/effort" color="#d62728"/>
       <curve name="/wheel/state/axle3_left/effort" color="#9467bd"/>
       <curve name="/wheel/state/axle3_right/effort" color="#8c564b"/>
       <curve name="/wheel/state/axle4_left/effort" color="#e377c2"/>
       <curve name="/wheel/state/axle4_right/effort" color="#7f7f7f"/>
      </plot>
     </DockArea>
     <DockArea name="commanded force">
      <plot mode="TimeSeries" style="Lines">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
       <curve name="/damper/command/axle1_left/effort" color="#1f77b4"/>
       <curve name="/damper/command/axle1_right/effort" color="#ff7f0e"/>
       <curve name="/damper/command/axle2_left/effort" color="#2ca02c"/>
       <curve name="/damper/command/axle2_right/effort" color="#d62728"/>
       <curve name="/damper/command/axle3_left/effort" color="#9467bd"/>
       <curve name="/damper/command/axle3_right/effort" color="#8c564b"/>
       <curve name="/damper/command/axle4_left/effort" color="#e377c2"/>
       <curve name="/damper/command/axle4_right/effort" color="#7f7f7f"/>
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <currentTabIndex index="0"/>
 </tabbed_widget>
 <use_relative_time_offset enabled="1"/>
 <previouslyLoaded_Datafiles/>
 <customMathEquations/>
 <snippets/>
</root>
