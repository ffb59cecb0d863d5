<!-- The included file does not exist. -->
<root BTCPP_format="4">
  <include path="no_such_file.xml"/>
  <BehaviorTree ID="Main">
    <AlwaysSuccess/>
  </BehaviorTree>
</root>
