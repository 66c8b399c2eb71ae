# docker/k8s's manifests, checked without a cluster (yaml-cpp)
onav_test(k8s_manifest_test SOURCE k8s_manifest_test.cpp DEPS yaml-cpp)
target_compile_definitions(k8s_manifest_test PRIVATE ONAV_K8S_DIR="${PROJECT_SOURCE_DIR}/docker/k8s")
