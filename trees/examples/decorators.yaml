# Composites and decorators of py_trees, written in YAML: parallel with a policy, retry,
# timeout, inverter, one_shot, and the blackboard leaves. Paste-able starting point:
#   consistnav-bt validate trees/examples/decorators.yaml
#   consistnav-bt show trees/examples/decorators.yaml --format dot
version: 1
name: decorators
description: Wait for a target with a deadline, then check the step budget with retries.
params:
  patience: 10        # ticks to wait for /episode/target before going on without it
  budget: 500
root:
  sequence:
    name: setup
    memory: true
    children:
      - one_shot:
          policy: on_completion
          child:
            SetBlackboardVariable: {variable_name: /episode/max_steps, variable_value: $budget}
      - parallel:
          name: target_or_deadline
          policy: success_on_one
          children:
            - WaitForBlackboardVariable: {variable_name: /episode/target}
            - TickCounter: {duration: $patience, completion_status: SUCCESS}
      - timeout:
          duration: 5.0
          child:
            retry:
              num_failures: 3
              child:
                CheckBlackboardVariableValue: {variable_name: /episode/max_steps, operator: ">", value: 0}
      - inverter: Failure
      - failure_is_success:
          CheckBlackboardVariableExists: {variable_name: /episode/id}
