// A hostile participant for tests/integration/security.sh, written against Cyclone's C API
// (not onav's wrappers or client library): it joins a domain with whatever security files it
// is given (none: plain DDS; files of another CA, or permissions signed by another CA: a
// forger), tries one thing, and prints one JSON line of what happened.
//
//   security_probe MODE DOMAIN [--seconds S] [--identity-ca F --cert F --key F
//                  --permissions-ca F --governance F --permissions F]
//   MODE  listen                 readers of the request topic in "onav.objectnav.request.*" and of
//                                the reply topic in "onav.objectnav.*": what arrives in S seconds
//         reader PARTITION       a reply reader in PARTITION (created? what it reads)
//         writer PARTITION KEY   a request writer in PARTITION: a hello as KEY (matched? answered?)
//         reply-writer PARTITION a reply writer in PARTITION (created? matched readers)
// Output: {"participant":true,"created":true,"error":"","matched":N,"samples":N,"discovered":N}
// where discovered counts the endpoints of onav's topics on the DCPSPublication and
// DCPSSubscription built-in topics.
#include <dds/dds.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "idl/objectnav.h"

namespace {

const char* kPlugins = "/usr/lib/x86_64-linux-gnu/libddsc0debian";

std::string json_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    if (static_cast<unsigned char>(c) >= 0x20) out += c;
  }
  return out;
}

struct Result {
  bool participant = false;
  bool created = false;
  std::string error;
  int matched = 0;
  int samples = 0;
  int discovered = 0;
  int answered = 0;
};

void print(const Result& r) {
  std::printf("{\"participant\":%s,\"created\":%s,\"error\":\"%s\",\"matched\":%d,\"samples\":%d,\"discovered\":%d,"
              "\"answered\":%d}\n",
              r.participant ? "true" : "false", r.created ? "true" : "false", json_escape(r.error).c_str(), r.matched,
              r.samples, r.discovered, r.answered);
}

dds_qos_t* partition_qos(const std::string& partition) {
  dds_qos_t* q = dds_create_qos();
  const char* p = partition.c_str();
  dds_qset_partition(q, 1, &p);
  return q;
}

// other participants' endpoints of onav's topics seen on a built-in topic
int count_discovered(dds_entity_t participant, dds_entity_t builtin) {
  const dds_entity_t reader = dds_create_reader(participant, builtin, nullptr, nullptr);
  if (reader < 0) return -1;
  dds_guid_t own;
  if (dds_get_guid(participant, &own) < 0) return -1;
  int n = 0;
  void* samples[64] = {};
  dds_sample_info_t infos[64];
  for (;;) {
    const dds_return_t got = dds_take(reader, samples, infos, 64, 64);
    if (got <= 0) break;
    for (int i = 0; i < got; ++i) {
      if (!infos[i].valid_data) continue;
      const auto* ep = static_cast<const dds_builtintopic_endpoint_t*>(samples[i]);
      if (std::memcmp(&ep->participant_key, &own, sizeof own) == 0) continue;
      if (ep->topic_name != nullptr && std::strncmp(ep->topic_name, "onav_", 5) == 0) ++n;
    }
    dds_return_loan(reader, samples, got);
  }
  dds_delete(reader);
  return n;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: security_probe MODE DOMAIN [ARGS] [--seconds S] [--cert F ...]\n");
    return 2;
  }
  const std::string mode = argv[1];
  const auto domain = static_cast<dds_domainid_t>(std::atoi(argv[2]));
  std::vector<std::string> positional;
  std::map<std::string, std::string> files;
  double seconds = 3;
  for (int i = 3; i < argc; ++i) {
    const std::string a = argv[i];
    if (a.rfind("--", 0) == 0 && i + 1 < argc) {
      if (a == "--seconds") {
        seconds = std::atof(argv[++i]);
      } else {
        files[a.substr(2)] = argv[++i];
      }
    } else {
      positional.push_back(a);
    }
  }

  Result r;
  dds_qos_t* pqos = dds_create_qos();
  if (!files.empty()) {
    const std::string plugins = std::getenv("ONAV_DDS_SECURITY_PLUGINS") ? std::getenv("ONAV_DDS_SECURITY_PLUGINS") : kPlugins;
    const std::vector<std::pair<std::string, std::string>> props = {
        {"dds.sec.auth.library.path", plugins + "/libdds_security_auth.so"},
        {"dds.sec.auth.library.init", "init_authentication"},
        {"dds.sec.auth.library.finalize", "finalize_authentication"},
        {"dds.sec.crypto.library.path", plugins + "/libdds_security_crypto.so"},
        {"dds.sec.crypto.library.init", "init_crypto"},
        {"dds.sec.crypto.library.finalize", "finalize_crypto"},
        {"dds.sec.access.library.path", plugins + "/libdds_security_ac.so"},
        {"dds.sec.access.library.init", "init_access_control"},
        {"dds.sec.access.library.finalize", "finalize_access_control"},
        {"dds.sec.auth.identity_ca", "file:" + files["identity-ca"]},
        {"dds.sec.auth.identity_certificate", "file:" + files["cert"]},
        {"dds.sec.auth.private_key", "file:" + files["key"]},
        {"dds.sec.access.permissions_ca", "file:" + files["permissions-ca"]},
        {"dds.sec.access.governance", "file:" + files["governance"]},
        {"dds.sec.access.permissions", "file:" + files["permissions"]},
    };
    for (const auto& [k, v] : props) dds_qset_prop(pqos, k.c_str(), v.c_str());
  }
  const dds_entity_t participant = dds_create_participant(domain, pqos, nullptr);
  dds_delete_qos(pqos);
  if (participant < 0) {
    r.error = std::string("dds_create_participant: ") + dds_strretcode(participant);
    print(r);
    return 0;
  }
  r.participant = true;
  const dds_entity_t req_topic =
      dds_create_topic(participant, &objectnav_Request_desc, "onav_objectnav_request", nullptr, nullptr);
  const dds_entity_t rep_topic =
      dds_create_topic(participant, &objectnav_Reply_desc, "onav_objectnav_reply", nullptr, nullptr);
  if (req_topic < 0 || rep_topic < 0) {
    r.error = std::string("dds_create_topic: ") + dds_strretcode(req_topic < 0 ? req_topic : rep_topic);
    print(r);
    dds_delete(participant);
    return 0;
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  const auto until_deadline = [&](auto&& body) {
    while (std::chrono::steady_clock::now() < deadline) {
      body();
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  };

  // readers: count what they match and take
  const auto read_all = [&](dds_entity_t reader, const dds_topic_descriptor_t& type) {
    void* sample = dds_alloc(type.m_size);
    dds_sample_info_t info;
    until_deadline([&] {
      void* ptrs[1] = {sample};
      while (dds_take(reader, ptrs, &info, 1, 1) > 0) {
        if (info.valid_data) ++r.samples;
      }
      const dds_return_t m = dds_get_matched_publications(reader, nullptr, 0);
      if (m > r.matched) r.matched = m;
    });
    dds_sample_free(sample, &type, DDS_FREE_ALL);
  };

  if (mode == "listen" || mode == "reader") {
    std::vector<std::pair<dds_entity_t, const dds_topic_descriptor_t*>> readers;
    const std::vector<std::pair<std::string, dds_entity_t>> wanted =
        mode == "listen" ? std::vector<std::pair<std::string, dds_entity_t>>{{"onav.objectnav.request.*", req_topic},
                                                                            {"onav.objectnav.*", rep_topic}}
                         : std::vector<std::pair<std::string, dds_entity_t>>{{positional.at(0), rep_topic}};
    r.created = true;
    for (const auto& [partition, topic] : wanted) {
      dds_qos_t* sq = partition_qos(partition);
      const dds_entity_t sub = dds_create_subscriber(participant, sq, nullptr);
      dds_delete_qos(sq);
      const dds_entity_t reader = sub < 0 ? sub : dds_create_reader(sub, topic, nullptr, nullptr);
      if (reader < 0) {
        r.created = false;
        r.error = "dds_create_reader (" + partition + "): " + dds_strretcode(reader);
        continue;
      }
      readers.emplace_back(reader, topic == req_topic ? &objectnav_Request_desc : &objectnav_Reply_desc);
    }
    // both readers in one window (the second's loop would otherwise start at the deadline)
    if (readers.size() == 1) {
      read_all(readers[0].first, *readers[0].second);
    } else if (!readers.empty()) {
      void* a = dds_alloc(objectnav_Request_desc.m_size);
      void* b = dds_alloc(objectnav_Reply_desc.m_size);
      dds_sample_info_t info;
      until_deadline([&] {
        for (auto [reader, sample] : {std::pair{readers[0].first, a}, std::pair{readers[1].first, b}}) {
          void* ptrs[1] = {sample};
          while (dds_take(reader, ptrs, &info, 1, 1) > 0) {
            if (info.valid_data) ++r.samples;
          }
          const dds_return_t m = dds_get_matched_publications(reader, nullptr, 0);
          if (m > r.matched) r.matched = m;
        }
      });
      dds_sample_free(a, &objectnav_Request_desc, DDS_FREE_ALL);
      dds_sample_free(b, &objectnav_Reply_desc, DDS_FREE_ALL);
    }
  } else if (mode == "writer" || mode == "reply-writer") {
    const bool request = mode == "writer";
    dds_qos_t* pq = partition_qos(positional.at(0));
    const dds_entity_t pub = dds_create_publisher(participant, pq, nullptr);
    dds_delete_qos(pq);
    const dds_entity_t writer = pub < 0 ? pub : dds_create_writer(pub, request ? req_topic : rep_topic, nullptr, nullptr);
    if (writer < 0) {
      r.error = "dds_create_writer (" + positional.at(0) + "): " + dds_strretcode(writer);
    } else {
      r.created = true;
      // a reader of its key's replies, where its permissions allow one (an answer proves the
      // server took the hello)
      dds_entity_t reader = 0;
      if (request && positional.size() > 1) {
        dds_qos_t* sq = partition_qos("onav.objectnav." + positional[1]);
        const dds_entity_t sub = dds_create_subscriber(participant, sq, nullptr);
        dds_delete_qos(sq);
        reader = sub < 0 ? sub : dds_create_reader(sub, rep_topic, nullptr, nullptr);
      }
      bool sent = false;
      std::chrono::steady_clock::time_point sent_at;
      objectnav_Reply* reply = static_cast<objectnav_Reply*>(dds_alloc(sizeof(objectnav_Reply)));
      until_deadline([&] {
        const dds_return_t m = dds_get_matched_subscriptions(writer, nullptr, 0);
        if (m > r.matched) r.matched = m;
        // the hello goes out once the server's reader matched and, where this probe can read
        // replies, again (the same request: the server answers a repeat from its record) every
        // 0.5 s until answered, as the client library retries: a reply written before the
        // server's writer matched this probe's reader is lost (volatile), and secure discovery
        // can take seconds under load
        const auto now = std::chrono::steady_clock::now();
        if (sent && reader > 0 && r.answered == 0 && now - sent_at > std::chrono::milliseconds(500)) sent = false;
        if (request && m > 0 && !sent && positional.size() > 1) {
          sent_at = now;
          objectnav_Request hello{};  // bounded strings: char arrays
          std::snprintf(hello.client, sizeof hello.client, "%s", positional[1].c_str());
          hello.seq = 1;
          hello.protocol_version = objectnav_PROTOCOL_VERSION;
          hello.call = objectnav_CALL_HELLO;
          std::snprintf(hello.agent, sizeof hello.agent, "probe");
          dds_write(writer, &hello);
          sent = true;
        }
        if (reader > 0) {
          void* ptrs[1] = {reply};
          dds_sample_info_t info;
          while (dds_take(reader, ptrs, &info, 1, 1) > 0) {
            if (info.valid_data) ++r.answered;
          }
        }
      });
      dds_sample_free(reply, &objectnav_Reply_desc, DDS_FREE_ALL);
    }
  } else {
    std::fprintf(stderr, "security_probe: unknown mode '%s'\n", mode.c_str());
    dds_delete(participant);
    return 2;
  }
  r.discovered = count_discovered(participant, DDS_BUILTIN_TOPIC_DCPSPUBLICATION) +
                 count_discovered(participant, DDS_BUILTIN_TOPIC_DCPSSUBSCRIPTION);
  print(r);
  dds_delete(participant);
  return 0;
}
