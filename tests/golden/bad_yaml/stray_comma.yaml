# expect 2:1: YAML syntax error: unexpected ','
, name: bad
