<!-- No BehaviorTree has the ID the SubTree names. -->
<root BTCPP_format="4">
  <BehaviorTree ID="Main">
    <Sequence>
      <SubTree ID="Approach"/>
    </Sequence>
  </BehaviorTree>
</root>
