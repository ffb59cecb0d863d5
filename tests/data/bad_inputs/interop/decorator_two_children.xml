<!-- A decorator takes exactly one child. -->
<root BTCPP_format="4">
  <BehaviorTree ID="Main">
    <Inverter>
      <AlwaysSuccess/>
      <AlwaysFailure/>
    </Inverter>
  </BehaviorTree>
</root>
