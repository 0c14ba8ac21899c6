vackf_acc_moments: gaussian
