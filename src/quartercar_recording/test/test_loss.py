"""Lost messages from the writers' sequence numbers, and the fraction of a run recorded."""
import json

from quartercar_recording.loss import SequenceGaps, counts_record, recorded_fractions


def gaps_of(*numbers):
    gaps = SequenceGaps()
    for number in numbers:
        gaps.add(number)
    return gaps


def test_gaps_between_received_numbers_are_lost_messages():
    assert gaps_of(1, 2, 3).count() == 0
    assert gaps_of(1, 2, 6, 7, 10).count() == 3 + 2
    assert gaps_of(40, 41).count() == 0          # a late joiner was never owed 1..39
    assert gaps_of(1, None, 2).count() == 0       # no number: nothing to tell


def test_several_writers_make_the_count_unknown():
    assert gaps_of(1, 2, 1, 3, 2).count() is None


def test_recorded_fraction_counts_gaps_and_the_tail_of_the_plant_topics():
    record = counts_record({"/plant/imu": 900, "/actuator/force": 990, "/two": 5},
                           {"/plant/imu": gaps_of(1, 2, 3), "/actuator/force": gaps_of(1, 5),
                            "/two": gaps_of(1, 1)})
    assert json.loads(record["/actuator/force"]) == {"received": 990, "lost": 3}
    fractions = recorded_fractions(record, 1000, ("/plant/imu",))
    assert fractions == {"/plant/imu": 0.9,                 # 100 steps never received, no gap
                         "/actuator/force": 990 / 993, "/two": None}
