// docker/k8s's sharded evaluation, checked without a cluster: no Kubernetes API server runs
// here, so neither `kubectl apply --dry-run` (it needs one for discovery and the OpenAPI schema)
// nor the API's own validation can. What this covers: every document is YAML with apiVersion,
// kind, a name and the onav namespace; the evaluation is an Indexed Job of N pods whose server
// serves shard $(index)/N into its own run directory (the index from the completion-index
// annotation, defined before its use); the agent container has no volume but a scratch /tmp, a
// read-only root, no capabilities, no privilege escalation and limits; a NetworkPolicy denies
// the pods all ingress and egress (server and agent share the pod's loopback); the merge Job
// names exactly shard-0 .. shard-(N-1). What it does not cover: the API's field schema.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <map>
#include <set>
#include <string>
#include <vector>

namespace {

std::vector<YAML::Node> documents(const std::string& file) {
  std::vector<YAML::Node> docs = YAML::LoadAllFromFile(std::string(ONAV_K8S_DIR) + "/" + file);
  for (const YAML::Node& d : docs) {
    EXPECT_TRUE(d["apiVersion"] && d["kind"] && d["metadata"]["name"]) << file << ": a document without apiVersion, kind or name";
    if (d["kind"].as<std::string>() != "Namespace") EXPECT_EQ(d["metadata"]["namespace"].as<std::string>(""), "onav") << file;
  }
  return docs;
}

YAML::Node find(const std::vector<YAML::Node>& docs, const std::string& kind) {
  for (const YAML::Node& d : docs)
    if (d["kind"].as<std::string>() == kind) return d;
  ADD_FAILURE() << "no " << kind;
  return YAML::Node();
}

YAML::Node container(const YAML::Node& pod_spec, const std::string& name) {
  for (const YAML::Node& c : pod_spec["containers"])
    if (c["name"].as<std::string>() == name) return c;
  ADD_FAILURE() << "no container " << name;
  return YAML::Node();
}

void expect_locked_down(const YAML::Node& c) {
  const std::string name = c["name"].as<std::string>();
  const YAML::Node sc = c["securityContext"];
  EXPECT_TRUE(sc["readOnlyRootFilesystem"].as<bool>(false)) << name;
  EXPECT_FALSE(sc["allowPrivilegeEscalation"].as<bool>(true)) << name;
  ASSERT_TRUE(sc["capabilities"]["drop"].IsSequence()) << name;
  EXPECT_EQ(sc["capabilities"]["drop"][0].as<std::string>(), "ALL") << name;
  EXPECT_TRUE(c["resources"]["limits"]["cpu"] && c["resources"]["limits"]["memory"]) << name << ": no limits";
}

TEST(K8sManifest, AnIndexedJobServesEachShardToAnIsolatedAgent) {
  const std::vector<YAML::Node> docs = documents("evaluation.yaml");
  const YAML::Node job = find(docs, "Job");
  ASSERT_TRUE(job);
  EXPECT_EQ(job["spec"]["completionMode"].as<std::string>(), "Indexed");
  const int n = job["spec"]["completions"].as<int>();
  EXPECT_GE(n, 2);
  EXPECT_EQ(job["spec"]["parallelism"].as<int>(), n);
  const YAML::Node pod = job["spec"]["template"]["spec"];
  EXPECT_FALSE(pod["automountServiceAccountToken"].as<bool>(true));

  const YAML::Node server = container(pod, "server");
  ASSERT_TRUE(server);
  ASSERT_EQ(server["args"].size(), 2u);
  EXPECT_EQ(server["args"][0].as<std::string>(), "--shard");
  EXPECT_EQ(server["args"][1].as<std::string>(), "$(ONAV_SHARD_INDEX)/" + std::to_string(n));
  std::map<std::string, size_t> defined;  // env name -> position
  for (size_t i = 0; i < server["env"].size(); ++i) defined[server["env"][i]["name"].as<std::string>()] = i;
  ASSERT_TRUE(defined.count("ONAV_SHARD_INDEX"));
  EXPECT_EQ(server["env"][defined["ONAV_SHARD_INDEX"]]["valueFrom"]["fieldRef"]["fieldPath"].as<std::string>(),
            "metadata.annotations['batch.kubernetes.io/job-completion-index']");
  ASSERT_TRUE(defined.count("ONAV_OUT"));
  EXPECT_LT(defined["ONAV_SHARD_INDEX"], defined["ONAV_OUT"]) << "$(VAR) expands only variables defined before";
  EXPECT_EQ(server["env"][defined["ONAV_OUT"]]["value"].as<std::string>(), "/runs/shard-$(ONAV_SHARD_INDEX)");
  for (const char* v : {"ONAV_SPLIT", "ONAV_SCENES", "ONAV_MODE", "CYCLONEDDS_URI"}) EXPECT_TRUE(defined.count(v)) << v;
  std::set<std::string> server_mounts;
  for (const YAML::Node& m : server["volumeMounts"]) server_mounts.insert(m["mountPath"].as<std::string>());
  EXPECT_TRUE(server_mounts.count("/runs") && server_mounts.count("/data"));
  expect_locked_down(server);

  const YAML::Node agent = container(pod, "agent");
  ASSERT_TRUE(agent);
  ASSERT_EQ(agent["volumeMounts"].size(), 1u) << "the agent gets a scratch /tmp and nothing else";
  const std::string agent_volume = agent["volumeMounts"][0]["name"].as<std::string>();
  EXPECT_EQ(agent["volumeMounts"][0]["mountPath"].as<std::string>(), "/tmp");
  for (const YAML::Node& v : pod["volumes"])
    if (v["name"].as<std::string>() == agent_volume) EXPECT_TRUE(v["emptyDir"]) << "the agent's /tmp is not scratch";
  expect_locked_down(agent);

  const YAML::Node policy = find(docs, "NetworkPolicy");
  ASSERT_TRUE(policy);
  EXPECT_EQ(policy["spec"]["podSelector"]["matchLabels"]["app"].as<std::string>(),
            job["spec"]["template"]["metadata"]["labels"]["app"].as<std::string>());
  std::set<std::string> types;
  for (const YAML::Node& t : policy["spec"]["policyTypes"]) types.insert(t.as<std::string>());
  EXPECT_TRUE(types.count("Egress") && types.count("Ingress"));
  EXPECT_EQ(policy["spec"]["egress"].size(), 0u);
  EXPECT_EQ(policy["spec"]["ingress"].size(), 0u);

  // the merge names every shard once, in order
  const YAML::Node merge = find(documents("merge.yaml"), "Job");
  ASSERT_TRUE(merge);
  const YAML::Node command = container(merge["spec"]["template"]["spec"], "merge")["command"];
  ASSERT_EQ(command.size(), static_cast<size_t>(3 + n));
  EXPECT_EQ(command[1].as<std::string>(), "--merge");
  for (int i = 0; i < n; ++i) EXPECT_EQ(command[3 + i].as<std::string>(), "/runs/shard-" + std::to_string(i));
}

}  // namespace
