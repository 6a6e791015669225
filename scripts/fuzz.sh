#!/usr/bin/env bash
# Bounded libFuzzer run of the NGSIM parser.
#   usage: scripts/fuzz.sh BUILD_DIR SECONDS
# BUILD_DIR is a build configured with -DMPDM_BUILD_FUZZERS=ON (clang). The corpus lives in
# BUILD_DIR/fuzz-corpus and grows across runs; it is seeded with small valid inputs of each
# NGSIM form. Exits non-zero when the fuzzer reports a crash, leak or sanitizer error; the
# reproducer is left in BUILD_DIR/fuzz-artifacts.
set -euo pipefail

if [ $# -ne 2 ]; then
  echo "usage: $0 BUILD_DIR SECONDS" >&2
  exit 2
fi
build_dir=$1
seconds=$2
fuzzer="$build_dir/bin/ngsim_parser_fuzzer"
if [ ! -x "$fuzzer" ]; then
  echo "fuzz: $fuzzer not found (configure with -DMPDM_BUILD_FUZZERS=ON and build ngsim_parser_fuzzer)" >&2
  exit 2
fi

corpus="$build_dir/fuzz-corpus"
artifacts="$build_dir/fuzz-artifacts"
mkdir -p "$corpus" "$artifacts"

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

log="$build_dir/fuzz.log"
status=0
"$fuzzer" -max_total_time="$seconds" -max_len=4096 -artifact_prefix="$artifacts/" \
  -print_final_stats=1 "$corpus" > "$log" 2>&1 || status=$?

execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || true)
units=$(find "$corpus" -type f | wc -l)
if [ "$status" -ne 0 ] || grep -qE '^==[0-9]+==ERROR|runtime error:|deadly signal' "$log"; then
  crash=$(ls -t "$artifacts" 2>/dev/null | head -1)
  echo "fuzz: FAILED after ${seconds}s (exit $status, ${execs:-?} runs); reproducer: $artifacts/${crash:-?}; log: $log"
  grep -m 5 -E 'ERROR|runtime error|deadly signal|terminate' "$log" >&2 || true
  exit 1
fi
echo "fuzz: ok, ${execs:-?} runs in ${seconds}s, no crash; corpus $units inputs ($corpus)"
