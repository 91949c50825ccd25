# One machine, every service in its own container: the broker, the far field and the near field of zone z1.
#   SCENE=wave2_stokes2_quick docker compose -p wavecouple -f deploy/compose.yaml up --build     # then: ... down
# SCENE names a shipped scene (wavecouple scenes) or a file under ./scenes of this checkout (mounted at
# /scenes: SCENE=/scenes/my.toml); a scene with more zones needs one nearfield service each (copy
# nearfield-z1, change the zone). Results: the named volume wavecouple-runs (docker volume inspect).
# The network is internal (no route out, no published port): only these containers reach the broker,
# which is why it may listen without credentials (--insecure). A service that dies is started again
# (restart: on-failure) and joins the broker's next try, resumed from the newest checkpoint (the volume).
# Several hosts: deploy/stack.yaml.
x-service: &service
  image: wavecouple:local
  networks: [flume]
  volumes:
    - ../scenes:/scenes:ro
    - runs:/runs                  # the broker's results, every service's checkpoint files

services:
  broker:
    <<: *service
    build:
      context: ..
      dockerfile: deploy/Containerfile
    command: ["serve", "broker", "--scene", "${SCENE:-wave2_stokes2_quick}", "--listen", "tcp/0.0.0.0:7447",
              "--insecure", "--out", "/runs/${SCENE:-wave2_stokes2_quick}", "--checkpoint-every", "50", "--restarts", "2"]
    volumes:
      - ../scenes:/scenes:ro
      - runs:/runs

  farfield:
    <<: *service
    command: ["serve", "farfield", "--connect", "tcp/broker:7447"]
    depends_on: [broker]
    restart: on-failure

  nearfield-z1:
    <<: *service
    command: ["serve", "nearfield", "--zone", "z1", "--connect", "tcp/broker:7447"]
    environment:
      NUMBA_NUM_THREADS: "${NEARFIELD_THREADS:-2}"   # the SPH's threads (a scene's zones.<i>.sph.threads can lower it)
    depends_on: [broker]
    restart: on-failure

networks:
  flume:
    driver: bridge
    internal: true

volumes:
  runs:
    name: wavecouple-runs
