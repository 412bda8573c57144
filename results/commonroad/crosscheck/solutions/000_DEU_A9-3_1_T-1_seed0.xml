<?xml version="1.0" ?>
<CommonRoadSolution benchmark_id="ST2:SA1:DEU_A9-3_1_T-1:2018b">
  <stTrajectory planningProblem="1">
    <stState>
      <x>331.22634</x>
      <y>-5863.5773</y>
      <steeringAngle>0.0</steeringAngle>
      <velocity>28.265600000000003</velocity>
      <orientation>0.0173</orientation>
      <yawRate>0.001309</yawRate>
      <slipAngle>-5.8917360216578974e-18</slipAngle>
      <time>0</time>
    </stState>
    <stState>
      <x>336.8612296547206</x>
      <y>-5863.379334252244</y>
      <steeringAngle>0.015185993189876214</steeringAngle>
      <velocity>28.146622182959167</velocity>
      <orientation>0.061683364041774755</orientation>
      <yawRate>0.2777379476327631</yawRate>
      <slipAngle>-0.01663022454285081</slipAngle>
      <time>1</time>
    </stState>
  </stTrajectory>
</CommonRoadSolution>
