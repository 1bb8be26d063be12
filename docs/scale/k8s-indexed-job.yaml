# A sharded PRT bake as a Kubernetes Indexed Job (docs/scale.md): `completions` pods, each with its own
# JOB_COMPLETION_INDEX (0 .. completions - 1, set by Kubernetes); Kubernetes does not tell a pod the count, so
# BOUNCE_SHARD_COUNT must equal `completions` (change both together). The parts land on a shared volume; when the Job
# has succeeded, one more pod (or any machine with the volume) runs
#   bounce bake --merge /bake/parts/part-*.prt --out /bake/bake.prt
# The image is any with bounce and a Vulkan driver (lavapipe works without a GPU). Interreflected bakes: one Job per
# round, round b > 0 with --previous /bake/parts/round-(b-1).prt (docs/scale.md "Interreflection").
apiVersion: batch/v1
kind: Job
metadata:
  name: bounce-bake
spec:
  completionMode: Indexed
  completions: 16
  parallelism: 16
  backoffLimitPerIndex: 2     # a failed shard is retried on its own (Kubernetes >= 1.29)
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: bake
          image: registry.example.com/bounce:latest
          command: ["sh", "-c", 'mkdir -p /bake/parts && exec bounce bake /bake/scene.gltf --order 5 --rays 1024
                    --shard auto --force --out /bake/parts/part-$JOB_COMPLETION_INDEX.prt']
          env:
            - name: BOUNCE_SHARD_COUNT
              value: "16"         # = completions
          resources:
            limits:
              nvidia.com/gpu: 1
          volumeMounts:
            - name: bake
              mountPath: /bake
      volumes:
        - name: bake
          persistentVolumeClaim:
            claimName: bounce-bake
