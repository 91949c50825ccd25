# Three hosts, one service each, as a Docker Swarm stack (one machine: deploy/compose.yaml):
#   docker stack deploy -c deploy/stack.yaml wavecouple
# The image must be on every node: build it on one (docker build -f deploy/Containerfile -t wavecouple:latest .),
# then push it to a registry the nodes can reach and name it in `image:`, or `docker save | docker load` on each.
# The run folder deploy/runs must exist on the broker node before the stack starts (mkdir -p deploy/runs).
# Label the nodes first:  docker node update --label-add wavecouple=broker  host-a   (farfield: host-b, nearfield: host-c)
# The broker's router listens on 7447 of host-a; the services connect to it by name (no multicast
# scouting, no gossip: every endpoint is explicit, see deploy/zenoh-*.json5).
# The scene lives only on the broker host: it is sent to the services at registration.
# Recovery: every 50 steps each service saves its state under /runs on its own node (a volume there, kept
# when swarm starts the task again); when one dies the broker resumes from the newest checkpoint as a new
# run, the others join it, and swarm's on-failure policy brings the dead one back to join as well.
# Who may connect and say what: the router runs deploy/zenoh-router-acl.json5 (user/password for every
# service, each role only its own keys); the passwords are swarm secrets, created once, e.g.
#   printf 'farfield:%s\nnearfield-z1:%s\n' "$FF_PW" "$NF_PW" | docker secret create wavecouple-users -
#   sed "s/CHANGE-ME/$FF_PW/" deploy/zenoh-client-auth.json5 | docker secret create wavecouple-farfield -
#   sed "s/CHANGE-ME/$NF_PW/; s/\"farfield\"/\"nearfield-z1\"/" deploy/zenoh-client-auth.json5 | docker secret create wavecouple-nearfield-z1 -
services:
  broker:
    image: wavecouple:latest
    command: ["serve", "broker", "--scene", "/scenes/wave2_stokes2_quick.toml",
              "--zenoh-config", "/deploy/zenoh-router-acl.json5", "--listen", "tcp/0.0.0.0:7447", "--out", "/runs/wave2",
              "--checkpoint-every", "50", "--restarts", "3"]
    ports:
      - target: 7447
        published: 7447
        protocol: tcp
        mode: host
    volumes:
      - ../scenes:/scenes:ro
      - ./:/deploy:ro
      - ./runs:/runs
    secrets:
      - source: wavecouple-users
        target: /etc/wavecouple/auth/users.txt
        mode: 0400
    networks: [flume]
    deploy:
      placement:
        constraints: ["node.labels.wavecouple == broker"]
      restart_policy: {condition: none}

  farfield:
    image: wavecouple:latest
    command: ["serve", "farfield", "--connect", "tcp/broker:7447",
              "--zenoh-config", "/run/secrets/wavecouple-farfield"]
    secrets: [wavecouple-farfield]
    volumes:
      - runs:/runs                # its checkpoint files, on this node
    networks: [flume]
    deploy:
      placement:
        constraints: ["node.labels.wavecouple == farfield"]
      restart_policy: {condition: on-failure, max_attempts: 3}

  nearfield-z1:
    image: wavecouple:latest
    command: ["serve", "nearfield", "--zone", "z1", "--connect", "tcp/broker:7447",
              "--zenoh-config", "/run/secrets/wavecouple-nearfield-z1"]
    secrets: [wavecouple-nearfield-z1]
    volumes:
      - runs:/runs                # its checkpoint files, on this node
    environment:
      NUMBA_NUM_THREADS: "16"   # the SPH's threads, unless the scene's zones.<i>.sph.threads sets fewer
    networks: [flume]
    deploy:
      placement:
        constraints: ["node.labels.wavecouple == nearfield"]
      restart_policy: {condition: on-failure, max_attempts: 3}

networks:
  flume:
    driver: overlay

volumes:
  runs: {}                        # a local volume on each service's node

secrets:
  wavecouple-users: {external: true}
  wavecouple-farfield: {external: true}
  wavecouple-nearfield-z1: {external: true}
