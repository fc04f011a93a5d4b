---
# Plain CPU nodes: the CPU backend (faster than Mesa's software GL), one thread per worker so
# that workers scale with cores (docs/benchmarks.md: 1.63x for 2 workers on 2 cores).
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
# bases (not resources): kustomize 2.0 in Debian's kubectl takes directories only there.
bases:
  - ../../base
patchesStrategicMerge:
  - config.yaml
