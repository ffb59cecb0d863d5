<!-- The file includes itself. -->
<root BTCPP_format="4">
  <include path="include_cycle.xml"/>
  <BehaviorTree ID="Main">
    <AlwaysSuccess/>
  </BehaviorTree>
</root>
