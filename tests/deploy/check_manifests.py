#!/usr/bin/env python3
"""Checks that deploy/ agrees with the programs it deploys, so the two cannot drift apart.

usage: check_manifests.py REPO_ROOT SERVER_BINARY LOAD_BINARY

Renders the base, both overlays and the load-test Job with `kubectl kustomize`, runs yamllint
over deploy/, and checks: every VOXELIZER_* setting names a real voxelizer-server flag; the
container runs with --config FILE, FILE is a key of a rendered ConfigMap mounted at that path, it
is TOML whose every key is a server flag, and the server accepts it with the pod's environment
(`voxelizer-server --config FILE --print-config`, which also says what the settings add up to);
the base and the image never set a file's key in the environment too (it would hide the file's);
with those settings, the listen port is the container port, both probes' gRPC port and the
Services' target, and the grace period exceeds the drain timeout; selectors match the pod labels;
the GPU overlay asks for a GPU, tolerates GPU nodes and spreads its workers over the GPUs
(--egl-device all, workers a multiple of nvidia.com/gpu); the Dockerfile's EXPOSE, ENV and
HEALTHCHECK and compose.yaml agree; the Job's flags are voxelize-load's and it targets the
headless Service.
"""
import os
import posixpath
import re
import subprocess
import sys
import tempfile
import tomllib

import yaml

# voxelizer-server flags that are not settings: neither a config file key nor VOXELIZER_*.
ACTIONS = {"help", "print-config"}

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


def env_name(key):
    return "VOXELIZER_" + key.upper().replace("-", "_")


def file_key(key):
    return key.replace("_", "-")


def config_arg(args):
    """The FILE of --config FILE or --config=FILE in a container's args, or None."""
    for i, a in enumerate(args):
        if a == "--config" and i + 1 < len(args):
            return args[i + 1]
        if a.startswith("--config="):
            return a[len("--config="):]
    return None


def mounted_file(pod, container, path, config_maps):
    """(ConfigMap name, text) of the ConfigMap key mounted at `path`, or (None, None)."""
    volumes = {v["name"]: v for v in pod.get("volumes", [])}
    for mount in container.get("volumeMounts", []):
        volume = volumes.get(mount["name"], {})
        name = volume.get("configMap", {}).get("name")
        if name not in config_maps:
            continue
        data = config_maps[name].get("data", {})
        # The file's path inside the volume: its items' paths, else the keys themselves.
        paths = {item["path"]: item["key"] for item in volume["configMap"].get("items", [])} or {k: k for k in data}
        if "subPath" in mount:
            inside = mount["subPath"] if mount["mountPath"] == path else None
        elif path.startswith(mount["mountPath"].rstrip("/") + "/"):
            inside = posixpath.relpath(path, mount["mountPath"])
        else:
            inside = None
        if inside in paths and paths[inside] in data:
            return name, data[paths[inside]]
    return None, None


def print_config(server, env, config_text):
    """What voxelizer-server makes of `env` and the config file: its --print-config, parsed."""
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "server.toml")
        with open(path, "w") as f:
            f.write(config_text)
        out = subprocess.run([server, "--config", path, "--print-config"], capture_output=True, text=True,
                             env={"PATH": os.environ.get("PATH", "/usr/bin:/bin"), **env})
    if out.returncode != 0:
        return out.returncode, out.stderr.strip().splitlines()[0] if out.stderr.strip() else "", None
    return 0, "", tomllib.loads(out.stdout)


def main():
    root, server, load = sys.argv[1:4]
    server_flags, load_flags = flags_of(server), flags_of(load)
    check({"listen", "workers", "drain-timeout-ms", "backend"} <= server_flags,
          "voxelizer-server --help lists its flags (%d found)" % len(server_flags))

    settings = server_flags - ACTIONS - {"config"}
    lint = subprocess.run(["yamllint", "-c", root + "/deploy/.yamllint", root + "/deploy"],
                          capture_output=True, text=True)
    check(lint.returncode == 0, "yamllint passes on deploy/ " + lint.stdout.strip()[:300])

    dockerfile = open(root + "/Dockerfile").read()
    image_env = dict(re.findall(r"\b(VOXELIZER_[A-Z0-9_]+)=(\S+)", dockerfile))

    for overlay in ("base", "overlays/cpu", "overlays/nvidia-gpu"):
        docs = render("%s/deploy/k8s/%s" % (root, overlay))
        overlay = overlay.split("/")[-1]
        by_kind = {}
        for d in docs:
            by_kind.setdefault(d["kind"], []).append(d)
        config_maps = {c["metadata"]["name"]: c for c in by_kind["ConfigMap"]}
        config = config_maps["voxelizer-config"]["data"]
        for key in config:
            check(key.startswith("VOXELIZER_") and env_flag(key) in server_flags - ACTIONS,
                  "%s: ConfigMap key %s is a server flag" % (overlay, key))
        deployment = by_kind["Deployment"][0]
        pod = deployment["spec"]["template"]["spec"]
        container = pod["containers"][0]

        # The config file: named by --config, mounted from a ConfigMap, read by the server.
        path = config_arg(container.get("args", []))
        check(path is not None, "%s: the container runs voxelizer-server --config FILE" % overlay)
        source, text = mounted_file(pod, container, path or "", config_maps)
        check(text is not None, "%s: --config %s is a key of a ConfigMap mounted there" % (overlay, path))
        text = text or ""
        try:
            keys = tomllib.loads(text)
        except tomllib.TOMLDecodeError as e:
            check(False, "%s: the config file in %s is TOML: %s" % (overlay, source, e))
            keys = {}
        for key in keys:
            hidden_by = [where for where, env in (("the image's ENV", image_env), ("ConfigMap voxelizer-config", config))
                         if env_name(file_key(key)) in env and (overlay == "base" or env is image_env)]
            check(file_key(key) in settings and not hidden_by,
                  "%s: config file key %s is a server flag, not hidden by the environment%s" % (
                      overlay, key, " (hidden by %s)" % " and ".join(hidden_by) if hidden_by else ""))
        env = dict(image_env, **config)  # envFrom over the image's ENV, as in the pod
        rc, error, effective = print_config(server, env, text)
        check(rc == 0, "%s: voxelizer-server --config FILE --print-config accepts the file and the environment%s"
              % (overlay, "" if rc == 0 else " (exit %d: %s)" % (rc, error)))
        if effective is None:
            continue
        rc, error, _ = print_config(server, env, text + "\nnot-a-server-flag = 1\n")
        check(rc == 2 and "not-a-server-flag" in error,
              "%s: ... and refuses the file with an unknown key, naming it (exit %d: %s)" % (overlay, rc, error))
        if overlay == "base":
            continue  # the overlays are what is deployed; the rest is checked on them

        port = port_of(effective["listen"])
        names = {p["name"]: p["containerPort"] for p in container["ports"]}
        check(names.get("grpc") == port, "%s: containerPort grpc == listen port %d" % (overlay, port))
        for probe in ("readinessProbe", "livenessProbe"):
            check(container[probe]["grpc"]["port"] == port, "%s: %s uses gRPC health on %d" % (overlay, probe, port))
        metrics_port = port_of(effective["metrics-listen"])
        annotations = deployment["spec"]["template"]["metadata"].get("annotations", {})
        check(names.get("metrics") == metrics_port and annotations.get("prometheus.io/scrape") == "true"
              and annotations.get("prometheus.io/port") == str(metrics_port),
              "%s: the metrics port %d is declared and annotated for scraping" % (overlay, metrics_port))
        drain_s = int(effective["drain-timeout-ms"]) / 1000.0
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
            workers = int(effective["workers"])
            check(effective.get("egl-device") == "all" and gpu and workers % int(gpu) == 0,
                  "nvidia-gpu: --egl-device all with workers (%d) a multiple of the GPUs asked for (%s)"
                  % (workers, gpu))
        else:
            check(gpu is None, "cpu: asks for no GPU")
            check(effective.get("backend") == "cpu", "cpu: the CPU backend")

    job = render(root + "/deploy/k8s/load-test")[0]
    args = job["spec"]["template"]["spec"]["containers"][0]["args"]
    for a in args:
        if a.startswith("--"):
            check(a[2:].split("=")[0] in load_flags, "load-test Job: %s is a voxelize-load flag" % a.split("=")[0])
    check("--target=dns:///voxelizer-headless:%d" % port in args, "load-test Job targets the headless Service")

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
