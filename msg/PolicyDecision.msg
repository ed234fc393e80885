# One decision of the active-perception policy (thesis Alg 15, Eq 5.8-5.18) and the reward of the
# previous action (Eq 5.20). Published on policy/decision once per policy step.
std_msgs/Header header

uint8 GO_LIKELY=0
uint8 GO_UNDEFINED=1
uint8 SCANNING=2
uint8 NONE=255

string scenario                 # DANGER or DISCOVER
string policy                   # deterministic | learned | dqn
uint32 step                     # 0-based index of this decision in the run
uint8 action                    # one of the constants above
string action_name
float64[3] priorities           # a_P = [alpha, beta, gamma] of the scenario (Eq 5.8)
float64[3] utilities            # [max_L, max_U, max_S] before weighting (Eq 5.15-5.17)
float64[3] weighted_utilities   # a_P * utilities (Eq 5.18)
int32 target_cluster            # index of the chosen cluster, -1 for SCANNING / NONE
geometry_msgs/Point target_centroid   # mean of the chosen cluster, map frame
geometry_msgs/PoseStamped goal  # goal sent to move_base
string outcome                  # navigation outcome of this decision's goal: SUCCEEDED, ABORTED, ...

float64 reward                  # Delta R_{t,t-1} of this step (Eq 5.20)
float64 cumulative_reward       # R_t (Eq 5.10)
uint32 people_detected          # p_t
uint32 people_common            # p_common_{t,t-1}
uint32 people_new               # p_new_{t,t-1}
uint32 people_lost              # p_lost_{t,t-1}
uint32 memory_size              # entries in the memory list (5.6.1)
