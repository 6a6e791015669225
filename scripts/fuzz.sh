#!/usr/bin/env bash
# Bounded libFuzzer runs of every fuzz target, one after the other, SECONDS each:
#   ngsim_parser_fuzzer    the recording readers (NGSIM, highD)
#   scene_json_fuzzer      the scene files of `mpdm plan`, planned on
#   planner_config_fuzzer  the planner configuration JSON
#   safetensors_fuzzer     model files, and the networks built from them
#   dds_message_fuzzer     hostile input messages through the planner node's path; decisions
#   usage: scripts/fuzz.sh BUILD_DIR SECONDS
# BUILD_DIR is a build configured with -DMPDM_BUILD_FUZZERS=ON (clang) with the `fuzzers` target
# built. Each corpus lives in BUILD_DIR/fuzz-corpus/<fuzzer> and grows across runs; it is seeded
# with small valid inputs and malformed ones near them. Exits non-zero when a fuzzer reports a
# crash, leak or sanitizer error; the reproducer is left in BUILD_DIR/fuzz-artifacts/<fuzzer>.
set -euo pipefail

if [ $# -ne 2 ]; then
  echo "usage: $0 BUILD_DIR SECONDS" >&2
  exit 2
fi
build_dir=$1
seconds=$2
fuzzers=(ngsim_parser_fuzzer scene_json_fuzzer planner_config_fuzzer safetensors_fuzzer
         dds_message_fuzzer)
for f in "${fuzzers[@]}"; do
  if [ ! -x "$build_dir/bin/$f" ]; then
    echo "fuzz: $build_dir/bin/$f not found (configure with -DMPDM_BUILD_FUZZERS=ON and build the fuzzers target)" >&2
    exit 2
  fi
done
repo=$(cd "$(dirname "$0")/.." && pwd)

corpus="$build_dir/fuzz-corpus/ngsim_parser_fuzzer"
mkdir -p "$corpus"

# Seeds: the original .txt form, a headerless CSV, the portal CSV, a subset CSV with CRLF line
# ends and a byte order mark, and a few malformed inputs near the valid ones.
cat > "$corpus/seed_txt" <<'SEED'
    2   13  437 1118846980200 16.467 35.381 6451137.641 1873344.962 14.5   4.9 2  40.00   0.00  2    0    0   0.00   0.00
    2   14  437 1118846980300 16.447 39.381 6451140.329 1873346.035 14.5   4.9 2  40.00   0.00  2    0    0   0.00   0.00
SEED
cat > "$corpus/seed_headerless_csv" <<'SEED'
7,100,20,1113433135300,5.5,100.25,1,2,15,6,3,30.5,1.5,4,6,8,50,1.64
7,101,20,1113433135400,5.5,103.25,1,2,15,6,3,30.5,1.5,4,6,8,50,1.64
SEED
cat > "$corpus/seed_portal" <<'SEED'
Vehicle_ID,Frame_ID,Total_Frames,Global_Time,Local_X,Local_Y,Global_X,Global_Y,v_length,v_Width,v_Class,v_Vel,v_Acc,Lane_ID,O_Zone,D_Zone,Int_ID,Section_ID,Direction,Movement,Preceding,Following,Space_Headway,Time_Headway,Location
515,2330,1123,1118848075000,30.034,188.062,6451203.729,1873252.549,13.5,6.4,2,37.52,11.2,3,,,,,,,500,523,85.1,2.27,us-101
515,2331,1123,1118848075100,30.1,191.9,6451204.0,1873255.0,13.5,6.4,2,38.6,11.2,3,NA,NA,NA,NA,NA,NA,500,523,85.0,2.2,us-101
1,15,505,1163019100100,59.3,32.6,2230520.1,1375611.8,14.8,7.4,2,0,0,1,101,213,0,1,2,1,0,8,0,0,lankershim
SEED
printf '\xef\xbb\xbfVehicle_ID,Frame_ID,Total_Frames,Global_Time,Local_X,Local_Y,v_Vel,v_Acc,Space_Headway,Time_Headway,Location\r\n31,63,465,1118846985200,53.509,38.625,35.687,0.000,60.021,1.68,us-101\r\n\r\n31,64,465,1118846985300,53.487,42.672,35.687,0.000,59.282,1.66,us-101' \
  > "$corpus/seed_subset_crlf"
cat > "$corpus/seed_minimal" <<'SEED'
Local_Y,Local_X,Frame_ID,Vehicle_ID
1.5,2.5,3,4
1.5,2.5,"4", 4
SEED
cat > "$corpus/seed_bad_duplicate" <<'SEED'
Vehicle_ID,Frame_ID,Local_X,Local_Y,Location
12,345,1,1,i-80
12,344,1,1,i-80
12,345,2,2,i-80
SEED
cat > "$corpus/seed_bad_values" <<'SEED'
Vehicle_ID,Frame_ID,Local_X,Local_Y,v_Vel,Lane_ID
3.5,1,nan,inf,1e999,99999999999
1,2,abc,,0x10
SEED
# highD: a tracks file at 5 Hz (two vehicles, a lane change, a gap), the meta files, bad values.
cat > "$corpus/seed_highd_tracks" <<'SEED'
frame,id,x,y,width,height,xVelocity,yVelocity,xAcceleration,yAcceleration,frontSightDistance,backSightDistance,dhw,thw,ttc,precedingXVelocity,precedingId,followingId,leftPrecedingId,leftAlongsideId,leftFollowingId,rightPrecedingId,rightAlongsideId,rightFollowingId,laneId
1,1,362.26,21.68,4.85,2.12,40.85,0.00,0.30,0.04,55.31,364.69,0.00,0.00,0.00,0.00,0,3,0,0,0,0,0,6,5
2,1,370.04,21.68,4.85,2.12,40.92,0.01,0.33,0.02,47.54,372.46,0.00,0.00,0.00,0.00,0,14,0,0,0,0,0,6,5
3,1,378.2,20.9,4.85,2.12,40.95,-1.2,0.33,0.02,47.54,372.46,0.00,0.00,0.00,0.00,0,14,0,0,0,0,0,6,4
6,1,402.2,18.9,4.85,2.12,40.95,-1.2,0.33,0.02,47.54,372.46,0.00,0.00,0.00,0.00,0,14,0,0,0,0,0,6,4
1,2,100.5,9.1,12.1,2.5,-25.3,0.10,0.00,0.00,55.31,364.69,0.00,0.00,0.00,0.00,0,3,0,0,0,0,0,6,2
2,2,95.4,9.1,12.1,2.5,-25.3,0.10,0.00,0.00,55.31,364.69,0.00,0.00,0.00,0.00,0,3,0,0,0,0,0,6,2
SEED
cat > "$corpus/seed_highd_meta" <<'SEED'
id,frameRate,locationId,speedLimit,month,weekDay,startTime,duration,totalDrivenDistance,totalDrivenTime,numVehicles,numCars,numTrucks,upperLaneMarkings,lowerLaneMarkings
1,5,2,-1.00,,,,901.40,410685.89,13860.80,1047,863,184,8.51;12.59;16.43,21.00;24.96;28.80
SEED
cat > "$corpus/seed_highd_tracks_meta" <<'SEED'
id,width,height,initialFrame,finalFrame,numFrames,class,drivingDirection,traveledDistance,minXVelocity,maxXVelocity,meanXVelocity,minDHW,minTHW,minTTC,numLaneChanges
1,4.85,2.12,1,7,7,Car,2,48.95,40.85,41.27,41.06,-1.00,-1.00,-1.00,0
2,12.10,2.50,1,26,26,Truck,1,162.18,32.04,32.87,32.47,113.36,3.53,-1.00,0
SEED
cat > "$corpus/seed_highd_bad" <<'SEED'
frame,id,x,y,width,height,xVelocity,yVelocity
1,1,nan,1e400,-4,2,1,0
1,1,0,0,4,2,1,0
0,-1,0,0,4,2
SEED

# Scenes of `mpdm plan` (cli/scene_io.h): a synthetic road with an ego and vehicles, and bad ones.
corpus="$build_dir/fuzz-corpus/scene_json_fuzzer"
mkdir -p "$corpus"
cat > "$corpus/seed_scene" <<'SEED'
{"road": {"main_lanes": 3, "length": 2000, "lane_width": 3.66, "curvature": 0},
 "ego": {"id": 0, "length": 4.5, "width": 1.8,
         "history": [{"x": 0, "y": -5.49, "heading": 0, "speed": 25, "accel": 0, "curvature": 0},
                     {"x": 2.5, "y": -5.49, "heading": 0, "speed": 25, "accel": 0, "curvature": 0}]},
 "vehicles": [{"id": 1, "history": [{"x": 30, "y": -5.49, "heading": 0, "speed": 20}]},
              {"id": 2, "history": [{"x": 10, "y": -1.83, "heading": 0, "speed": 28}]}],
 "route": {"target_lane": 3, "exit_s": 800}, "desired_speed": 29, "stamp": 0}
SEED
cat > "$corpus/seed_scene_bad" <<'SEED'
{"road": {"main_lanes": -1, "curvature": 1e9}, "ego": {"id": 0, "history": []},
 "vehicles": [{"id": 0, "history": [{"x": "a"}]}], "route": []}
SEED
# Planner configurations: the shipped ones, an empty one, bad ones.
corpus="$build_dir/fuzz-corpus/planner_config_fuzzer"
mkdir -p "$corpus"
cp "$repo"/planner/data/*.json "$corpus/"
echo '{}' > "$corpus/seed_empty"
echo '{"horizon": -1, "dt": 0, "weights": {"efficiency": 2}, "rollout_threads": 1e9}' > "$corpus/seed_bad"
# Model files: the two smallest bundled models (SIMP, VLSTM).
corpus="$build_dir/fuzz-corpus/safetensors_fuzzer"
mkdir -p "$corpus"
cp "$repo/models/simp.safetensors" "$repo/models/vlstm.safetensors" "$corpus/"
# Message scripts: any bytes are a script; a few to start from.
corpus="$build_dir/fuzz-corpus/dds_message_fuzzer"
mkdir -p "$corpus"
head -c 512 /dev/zero > "$corpus/seed_zeros"
printf '%s' "$(seq 1 200 | tr -d '\n')" > "$corpus/seed_digits"

status=0
for f in "${fuzzers[@]}"; do
  max_len=4096
  [ "$f" = safetensors_fuzzer ] && max_len=65536
  corpus="$build_dir/fuzz-corpus/$f"
  artifacts="$build_dir/fuzz-artifacts/$f"
  log="$build_dir/fuzz-$f.log"
  mkdir -p "$artifacts"
  rc=0
  "$build_dir/bin/$f" -max_total_time="$seconds" -max_len="$max_len" -rss_limit_mb=2048 \
    -artifact_prefix="$artifacts/" -print_final_stats=1 "$corpus" > "$log" 2>&1 || rc=$?
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || true)
  units=$(find "$corpus" -type f | wc -l)
  if [ "$rc" -ne 0 ] || grep -qE '^==[0-9]+==ERROR|runtime error:|deadly signal' "$log"; then
    crash=$(ls -t "$artifacts" 2>/dev/null | head -1)
    echo "fuzz: $f FAILED after ${seconds}s (exit $rc, ${execs:-?} runs); reproducer: $artifacts/${crash:-?}; log: $log"
    grep -m 5 -E 'ERROR|runtime error|deadly signal|terminate|what\(\)' "$log" >&2 || true
    status=1
  else
    echo "fuzz: $f ok, ${execs:-?} runs in ${seconds}s, no crash; corpus $units inputs ($corpus)"
  fi
done
exit $status
