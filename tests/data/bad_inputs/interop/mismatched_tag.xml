<!-- Not well-formed: the closing tag does not match. -->
<root BTCPP_format="4">
  <BehaviorTree ID="Main">
    <Sequence>
      <AlwaysSuccess>
    </Sequence>
  </BehaviorTree>
</root>
