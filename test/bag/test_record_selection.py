"""solartrack_bag.record: which topics a recorder takes and how it subscribes (ros2 bag rules)."""

import pytest
from solartrack_bag.qos import QOS_DEFAULT, QOS_LATCHED, QOS_SENSOR_DATA
from solartrack_bag.record import is_hidden, Selection, subscription_qos


def test_hidden_topics_are_left_out_unless_asked_or_named():
    assert is_hidden('/_internal/x') and is_hidden('/a/_b') and not is_hidden('/a/b_c')
    everything = Selection(all_topics=True)
    assert everything.wants('/joint_states') and not everything.wants('/_hidden')
    assert Selection(all_topics=True, include_hidden=True).wants('/_hidden')
    assert Selection(topics=('/_hidden',)).wants('/_hidden')
    assert not Selection(regex='hidden').wants('/_hidden')


def test_regex_and_exclude_follow_re_search():
    selection = Selection(regex='^/solartrack/', exclude='metrics')
    assert selection.wants('/solartrack/energy')
    assert not selection.wants('/solartrack/metrics_settled')
    assert not selection.wants('/joint_states')
    assert not Selection(topics=('/a',), exclude='^/a$').wants('/a')  # exclude wins


@pytest.mark.parametrize('kwargs, field', [({'regex': '('}, 'regex'),
                                           ({'all_topics': True, 'exclude': '['}, 'exclude'),
                                           ({'topics': ('relative',)}, 'topics'),
                                           ({}, 'nothing to record')])
def test_bad_selections_are_refused_by_name(kwargs, field):
    with pytest.raises(ValueError, match=field):
        Selection(**kwargs)


def test_subscription_qos_adapts_to_the_offers():
    assert subscription_qos([QOS_DEFAULT]).reliability == 'reliable'
    assert subscription_qos([QOS_DEFAULT]).history == 'keep_all'
    # One best-effort publisher: a reliable reader would not match it.
    mixed = subscription_qos([QOS_DEFAULT, QOS_SENSOR_DATA])
    assert (mixed.reliability, mixed.history) == ('best_effort', 'keep_last')
    assert subscription_qos([QOS_LATCHED]).durability == 'transient_local'
    # Transient local only when every publisher offers it.
    assert subscription_qos([QOS_LATCHED, QOS_DEFAULT]).durability == 'volatile'
    assert subscription_qos([]).reliability == 'reliable'
