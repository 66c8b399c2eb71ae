onav_test(baselines_test SOURCE baselines_test.cpp DEPS onav_baselines onav_client)
if(TARGET onav_policy)
  onav_test(policy_net_test SOURCE policy/policy_net_test.cpp DEPS onav_policy torch)
  onav_test(checkpoint_test SOURCE policy/checkpoint_test.cpp DEPS onav_policy torch)
  onav_test(policy_agent_test SOURCE policy/policy_agent_test.cpp DEPS onav_policy torch)
  onav_torch_pch(policy_net_test checkpoint_test policy_agent_test)
endif()

# onav-agent's offline policy commands (the end-to-end run against onav-server is in
# tests/integration)
if(TARGET onav-agent AND TARGET onav_policy)
  add_test(NAME onav_agent.describe COMMAND onav-agent describe --actions 4)
  set_tests_properties(onav_agent.describe PROPERTIES PASS_REGULAR_EXPRESSION "trainable parameters: 5071749")
  # the shipped starter checkpoint loads whole, with the weights its README names
  add_test(NAME onav_agent.describe_starter
    COMMAND onav-agent describe --checkpoint ${PROJECT_SOURCE_DIR}/agent/checkpoints/onav-starter.ckpt)
  set_tests_properties(onav_agent.describe_starter PROPERTIES PASS_REGULAR_EXPRESSION
    "trainable parameters: 4772466.*weights_sha256: dc7c359cca50064e90cbf448f27d8576995b7c834b12e41fd50de840cb148578")
  # and the shipped segmenter (agent/checkpoints/README.md)
  add_test(NAME onav_agent.describe_segmenter
    COMMAND onav-agent describe --segmenter ${PROJECT_SOURCE_DIR}/agent/checkpoints/onav-segmenter.ckpt)
  set_tests_properties(onav_agent.describe_segmenter PROPERTIES PASS_REGULAR_EXPRESSION
    "base 32 channels.*segmenting at 160x120.*trainable parameters: 6001846.*weights_sha256: fee3c94b64a1f58768f7f73e52f20295e16f2fa4432eb31b4f2f850387f92b7b")
  add_test(NAME onav_agent.describe_tether COMMAND onav-agent describe --tether)
  set_tests_properties(onav_agent.describe_tether PROPERTIES PASS_REGULAR_EXPRESSION "trainable parameters: 5073522")
  add_test(NAME onav_agent.init_checkpoint
    COMMAND sh -c "$<TARGET_FILE:onav-agent> init-checkpoint \"$1\" --seed 3 && $<TARGET_FILE:onav-agent> describe --checkpoint \"$1\" && rm -f \"$1\""
      sh ${CMAKE_CURRENT_BINARY_DIR}/onav_agent_init_test.ckpt)
  set_tests_properties(onav_agent.init_checkpoint PROPERTIES
    PASS_REGULAR_EXPRESSION "trainable parameters: 5072143.*frames: 0.*weights_sha256: [0-9a-f]+")
  add_test(NAME onav_agent.refuses_truncated_checkpoint
    COMMAND sh -c "head -c 1000 \"$1\" > \"$1.cut\" 2>/dev/null; $<TARGET_FILE:onav-agent> describe --checkpoint \"$1.cut\"; rc=$?; rm -f \"$1.cut\"; exit $rc"
      sh ${CMAKE_BINARY_DIR}/bin/onav-agent)
  set_tests_properties(onav_agent.refuses_truncated_checkpoint PROPERTIES
    PASS_REGULAR_EXPRESSION "onav-agent: .*onav-agent.cut: not a readable checkpoint")
  # the subcommands' refusals, each naming what is wrong
  add_test(NAME onav_agent.needs_a_subcommand COMMAND onav-agent)
  set_tests_properties(onav_agent.needs_a_subcommand PROPERTIES
    PASS_REGULAR_EXPRESSION "A subcommand is required")
  add_test(NAME onav_agent.play_needs_an_agent COMMAND onav-agent play)
  set_tests_properties(onav_agent.play_needs_an_agent PROPERTIES
    PASS_REGULAR_EXPRESSION "onav-agent: play: --baseline \\(random or forward\\) or --checkpoint FILE is required")
  add_test(NAME onav_agent.play_refuses_policy_options_for_a_baseline COMMAND onav-agent play --baseline random --greedy)
  set_tests_properties(onav_agent.play_refuses_policy_options_for_a_baseline PROPERTIES
    PASS_REGULAR_EXPRESSION "--greedy requires --checkpoint")
  add_test(NAME onav_agent.describe_refuses_an_architecture_beside_a_checkpoint
    COMMAND onav-agent describe --checkpoint policy.ckpt --tether)
  set_tests_properties(onav_agent.describe_refuses_an_architecture_beside_a_checkpoint PROPERTIES
    PASS_REGULAR_EXPRESSION "onav-agent: describe: a checkpoint says its architecture; drop --actions and --tether")
  add_test(NAME onav_agent.init_checkpoint_refuses_a_segmenters_option
    COMMAND onav-agent init-checkpoint policy.ckpt --backbone 18)
  set_tests_properties(onav_agent.init_checkpoint_refuses_a_segmenters_option PROPERTIES
    PASS_REGULAR_EXPRESSION "--backbone")
endif()
if(TARGET onav_policy)
  onav_test(rednet_test SOURCE policy/rednet_test.cpp DEPS onav_policy torch)
  onav_torch_pch(rednet_test)
endif()
