<!-- A control needs at least one child. -->
<root BTCPP_format="4">
  <BehaviorTree ID="Main">
    <Fallback/>
  </BehaviorTree>
</root>
