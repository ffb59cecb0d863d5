<!-- RetryUntilSuccessful's port is num_attempts. -->
<root BTCPP_format="4">
  <BehaviorTree ID="Main">
    <RetryUntilSuccessful num_attemps="3">
      <AlwaysSuccess/>
    </RetryUntilSuccessful>
  </BehaviorTree>
</root>
