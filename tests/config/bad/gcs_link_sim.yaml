# expect: gcs.link: 'sim' is a vehicle, not a GCS (e.g. udpout:127.0.0.1:14550), got 'sim'
gcs:
  link: sim
