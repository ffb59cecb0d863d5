<!-- A Nav2 leaf, imported without --leaf-map or --placeholders. -->
<root BTCPP_format="4">
  <BehaviorTree ID="Main">
    <Sequence>
      <AlwaysSuccess/>
      <FollowPath path="{path}"/>
    </Sequence>
  </BehaviorTree>
</root>
