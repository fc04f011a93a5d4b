#!/usr/bin/env python3
"""Checks that deploy/ agrees with the programs it deploys, so the two cannot drift apart.

usage: check_manifests.py REPO_ROOT SERVER_BINARY LOAD_BINARY

Renders both overlays and the load-test Job with `kubectl kustomize`, runs yamllint over deploy/,
and checks: every VOXELIZER_* setting names a real voxelizer-server flag; the listen port is the
container port, both probes' gRPC port and the Services' target; the grace period exceeds the
drain timeout; selectors match the pod labels; the GPU overlay asks for a GPU and tolerates GPU
nodes; the Dockerfile's EXPOSE, ENV and HEALTHCHECK and compose.yaml agree; the Job's flags are
voxelize-load's and it targets the headless Service.
"""
import re
import subprocess
import sys

import yaml

failures = []


def check(ok, what):
    print(("ok: " if ok else "FAIL: ") + what)
    if not ok:
        failures.append(what)


def flags_of(binary):
    out = subprocess.run([binary, "--help"], capture_output=True, text=True).stdout
    return set(re.findall(r"^\s+(?:-\w, )?--([a-z0-9-]+)", out, re.M))


def env_flag(key):
    return key[len("VOXELIZER_"):].lower().replace("_", "-")


def render(path):
    out = subprocess.run(["kubectl", "kustomize", path], capture_output=True, text=True)
    check(out.returncode == 0, "kubectl kustomize %s renders" % path + ("" if out.returncode == 0 else ": " + out.stderr[:300]))
    return [d for d in yaml.safe_load_all(out.stdout) if d]


def port_of(listen):
    return int(listen.rsplit(":", 1)[1])


def main():
    root, server, load = sys.argv[1:4]
    server_flags, load_flags = flags_of(server), flags_of(load)
    check({"listen", "workers", "drain-timeout-ms", "backend"} <= server_flags,
          "voxelizer-server --help lists its flags (%d found)" % len(server_flags))

    lint = subprocess.run(["yamllint", "-c", root + "/deploy/.yamllint", root + "/deploy"],
                          capture_output=True, text=True)
    check(lint.returncode == 0, "yamllint passes on deploy/ " + lint.stdout.strip()[:300])

    for overlay in ("cpu", "nvidia-gpu"):
        docs = render("%s/deploy/k8s/overlays/%s" % (root, overlay))
        by_kind = {}
        for d in docs:
            by_kind.setdefault(d["kind"], []).append(d)
        config = by_kind["ConfigMap"][0]["data"]
        for key in config:
            check(key.startswith("VOXELIZER_") and env_flag(key) in server_flags,
                  "%s: ConfigMap key %s is a server flag" % (overlay, key))
        port = port_of(config["VOXELIZER_LISTEN"])
        deployment = by_kind["Deployment"][0]
        pod = deployment["spec"]["template"]["spec"]
        container = pod["containers"][0]
        names = {p["name"]: p["containerPort"] for p in container["ports"]}
        check(names.get("grpc") == port, "%s: containerPort grpc == listen port %d" % (overlay, port))
        for probe in ("readinessProbe", "livenessProbe"):
            check(container[probe]["grpc"]["port"] == port, "%s: %s uses gRPC health on %d" % (overlay, probe, port))
        metrics_port = port_of(config["VOXELIZER_METRICS_LISTEN"])
        annotations = deployment["spec"]["template"]["metadata"].get("annotations", {})
        check(names.get("metrics") == metrics_port and annotations.get("prometheus.io/scrape") == "true"
              and annotations.get("prometheus.io/port") == str(metrics_port),
              "%s: the metrics port %d is declared and annotated for scraping" % (overlay, metrics_port))
        drain_s = int(config["VOXELIZER_DRAIN_TIMEOUT_MS"]) / 1000.0
        check(pod["terminationGracePeriodSeconds"] > drain_s,
              "%s: terminationGracePeriodSeconds %s > drain timeout %.0f s" % (
                  overlay, pod["terminationGracePeriodSeconds"], drain_s))
        labels = deployment["spec"]["template"]["metadata"]["labels"]
        check(deployment["spec"]["selector"]["matchLabels"].items() <= labels.items(),
              "%s: the Deployment selects its pods" % overlay)
        services = {s["metadata"]["name"]: s for s in by_kind["Service"]}
        for name, service in services.items():
            spec = service["spec"]
            check(spec["selector"].items() <= labels.items(), "%s: Service %s selects the pods" % (overlay, name))
            check(all(p["targetPort"] in ("grpc", port) and p["port"] == port for p in spec["ports"]),
                  "%s: Service %s forwards %d to the grpc port" % (overlay, name, port))
        check(services.get("voxelizer-headless", {}).get("spec", {}).get("clusterIP") == "None",
              "%s: a headless Service for client-side round-robin" % overlay)
        pdb = by_kind["PodDisruptionBudget"][0]["spec"]
        check(pdb["selector"]["matchLabels"].items() <= labels.items(), "%s: the PDB selects the pods" % overlay)
        hpa = by_kind["HorizontalPodAutoscaler"][0]["spec"]
        check(hpa["scaleTargetRef"]["name"] == deployment["metadata"]["name"], "%s: the HPA scales the Deployment" % overlay)
        gpu = container.get("resources", {}).get("limits", {}).get("nvidia.com/gpu")
        tolerates = any(t.get("key") == "nvidia.com/gpu" for t in pod.get("tolerations", []))
        if overlay == "nvidia-gpu":
            check(gpu == 1 and tolerates, "nvidia-gpu: asks for one GPU and tolerates GPU nodes")
        else:
            check(gpu is None, "cpu: asks for no GPU")
            check(config.get("VOXELIZER_BACKEND") == "cpu", "cpu: the CPU backend")

    job = render(root + "/deploy/k8s/load-test")[0]
    args = job["spec"]["template"]["spec"]["containers"][0]["args"]
    for a in args:
        if a.startswith("--"):
            check(a[2:].split("=")[0] in load_flags, "load-test Job: %s is a voxelize-load flag" % a.split("=")[0])
    check("--target=dns:///voxelizer-headless:%d" % port in args, "load-test Job targets the headless Service")

    dockerfile = open(root + "/Dockerfile").read()
    expose = int(re.search(r"^EXPOSE (\d+)", dockerfile, re.M).group(1))
    listen = port_of(re.search(r"VOXELIZER_LISTEN=(\S+)", dockerfile).group(1))
    check(expose == listen == port, "Dockerfile: EXPOSE and VOXELIZER_LISTEN use %d" % port)
    check(re.search(r'HEALTHCHECK[\s\S]*?voxelize --health .*\$\{VOXELIZER_LISTEN##\*:\}', dockerfile) is not None,
          "Dockerfile: the HEALTHCHECK asks the port VOXELIZER_LISTEN names")
    check("NVIDIA_DRIVER_CAPABILITIES=compute,graphics,utility" in dockerfile, "Dockerfile: NVIDIA graphics capability")
    check(re.search(r"^USER (?!root|0\b)", dockerfile, re.M) is not None, "Dockerfile: a non-root user")

    compose = yaml.safe_load(open(root + "/deploy/compose.yaml"))["services"]["voxelizer"]
    for key in compose["environment"]:
        check(env_flag(key) in server_flags, "compose.yaml: %s is a server flag" % key)
    check(compose["ports"] == ["%d:%d" % (port, port)], "compose.yaml publishes %d" % port)
    grace = int(compose["stop_grace_period"].rstrip("s"))
    check(grace > int(compose["environment"]["VOXELIZER_DRAIN_TIMEOUT_MS"]) / 1000, "compose.yaml: grace period > drain timeout")

    print("%d failed" % len(failures))
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
