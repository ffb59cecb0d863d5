<!-- Repeat's num_cycles is an int. -->
<root BTCPP_format="4">
  <BehaviorTree ID="Main">
    <Repeat num_cycles="three">
      <AlwaysSuccess/>
    </Repeat>
  </BehaviorTree>
</root>
