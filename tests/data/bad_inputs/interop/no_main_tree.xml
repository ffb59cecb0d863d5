<!-- Two trees and no main_tree_to_execute: BT.CPP cannot tell which to run. -->
<root BTCPP_format="4">
  <BehaviorTree ID="A">
    <AlwaysSuccess/>
  </BehaviorTree>
  <BehaviorTree ID="B">
    <AlwaysFailure/>
  </BehaviorTree>
</root>
