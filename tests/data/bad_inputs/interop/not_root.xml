<!-- BT.CPP needs the root element to be <root>. -->
<tree BTCPP_format="4">
  <BehaviorTree ID="Main">
    <AlwaysSuccess/>
  </BehaviorTree>
</tree>
