# expect 2:1: error: missing required key 'probe' in the setup file
machine: ../../../machines/bc-trunnion.yaml
