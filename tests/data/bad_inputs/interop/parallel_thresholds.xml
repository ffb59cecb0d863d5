<!-- BT.CPP's Parallel stops at its thresholds; not one our export wrote (no _parallel), so no equivalent. -->
<root BTCPP_format="4">
  <BehaviorTree ID="Main">
    <Parallel success_count="1" failure_count="1">
      <AlwaysSuccess/>
      <AlwaysFailure/>
    </Parallel>
  </BehaviorTree>
</root>
