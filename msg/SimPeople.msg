# Ground truth people of the simulator, published on sim/people.
std_msgs/Header header
social_active_perception/SimPerson[] people
