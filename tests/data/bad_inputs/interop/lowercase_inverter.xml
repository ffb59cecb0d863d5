<!-- Nav2's docking example style: a built-in written in lower case (BT.CPP: "Node not recognized: inverter"). -->
<root BTCPP_format="4">
  <BehaviorTree ID="Dock">
    <Sequence>
      <inverter>
        <AlwaysFailure/>
      </inverter>
    </Sequence>
  </BehaviorTree>
</root>
