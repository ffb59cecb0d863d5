<!-- An action has no children. -->
<root BTCPP_format="4">
  <BehaviorTree ID="Main">
    <AlwaysSuccess>
      <AlwaysFailure/>
    </AlwaysSuccess>
  </BehaviorTree>
</root>
