# Three hosts, one service each, as a Docker Swarm stack:
#   docker stack deploy -c deploy/compose.yaml wavecouple
# Label the nodes first:  docker node update --label-add wavecouple=broker  host-a   (farfield: host-b, nearfield: host-c)
# The broker's router listens on 7447 of host-a; the services connect to it by name (no multicast
# scouting, no gossip: every endpoint is explicit, see deploy/zenoh-*.json5).
# The scene lives only on the broker host: it is sent to the services at registration.
services:
  broker:
    image: wavecouple:latest
    command: ["wavecouple", "serve", "broker", "--scene", "/scenes/wave2_stokes2_quick.toml",
              "--listen", "tcp/0.0.0.0:7447", "--out", "/runs/wave2"]
    ports:
      - target: 7447
        published: 7447
        protocol: tcp
        mode: host
    volumes:
      - ../scenes:/scenes:ro
      - ./runs:/runs
    networks: [flume]
    deploy:
      placement:
        constraints: ["node.labels.wavecouple == broker"]
      restart_policy: {condition: none}

  farfield:
    image: wavecouple:latest
    command: ["wavecouple", "serve", "farfield", "--connect", "tcp/broker:7447"]
    networks: [flume]
    deploy:
      placement:
        constraints: ["node.labels.wavecouple == farfield"]
      restart_policy: {condition: on-failure, max_attempts: 3}

  nearfield-z1:
    image: wavecouple:latest
    command: ["wavecouple", "serve", "nearfield", "--zone", "z1", "--connect", "tcp/broker:7447"]
    environment:
      NUMBA_NUM_THREADS: "16"
    networks: [flume]
    deploy:
      placement:
        constraints: ["node.labels.wavecouple == nearfield"]
      restart_policy: {condition: on-failure, max_attempts: 3}

networks:
  flume:
    driver: overlay
